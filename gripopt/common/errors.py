"""The one root of the errors gripopt raises for its user to act on.

Every such error — a bad task file, a unit that cannot be read, a design whose fingers
cannot be built, a store that cannot be used — is a :class:`GripoptError`, so a program
that calls gripopt can ``except gripopt.GripoptError`` and leave every other exception
(a bug) alone. The CLI does that: a GripoptError is one message and exit 2. Each class
also keeps the built-in base it had (``ValueError``, ``RuntimeError``, ``OSError``).
"""

from __future__ import annotations

__all__ = ["GripoptError"]


class GripoptError(Exception):
    """An error the user can act on; the message says what to change."""
