"""The error of the input boundary: a task file, an override or a command-line value
that cannot be read.

Its own module because every other module of :mod:`gripopt.task` raises it, the YAML
reader at the bottom as much as the loader at the top.
"""

from gripopt.common.errors import GripoptError


class TaskError(GripoptError, ValueError):
    """A task file (or an override) is invalid. The message names file and field."""
