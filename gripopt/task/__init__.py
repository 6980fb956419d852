"""Task files: the one input boundary.

``load_task(path) -> Task`` reads a YAML task file, applies ``--set`` overrides,
converts every quantity to SI and validates it. After it nothing downstream re-parses
or re-checks units (docs/decisions.md–2).

Every field is declared once, as a field of the frozen dataclasses of the sections, with
its dimension, default, accepted range and help text in the field's metadata. That one
declaration drives parsing, validation, the error messages and (for the finger's
design variables) the optimizer bounds.

One module per concept, each importing only the ones before it:

- :mod:`.errors`: :class:`TaskError`, what every module raises;
- :mod:`.yaml_input`: reading YAML safely (bounded nesting and alias expansion, keys
  given twice) and writing a task document back;
- :mod:`.fields`: the declaration language (:func:`quantity`, :func:`integer`,
  :func:`choice`, ...) and the reading of a value against its declaration;
- :mod:`.design`: the design variables, the finger families, :class:`Design`;
- :mod:`.mount`: the mount presets and mount files, and what a mount must say;
- :mod:`.meshes`: the part's meshes, loaded, repaired and checked (the one module that
  uses :mod:`gripopt.geometry`);
- :mod:`.sections`: the task's sections as declared dataclasses, and :class:`Task`;
- :mod:`.overrides`: the ``--set`` overrides;
- :mod:`.values`: command-line values (``--design``, options checked by a declaration);
- :mod:`.load`: :func:`load_task`, the file read, overridden and validated.

The names every caller imports are re-exported here (``from gripopt.task import
load_task, Task``).
"""

from gripopt.task.design import (
    COMPACTNESS_FAMILIES,
    DEFAULT_COMPACTNESS_WEIGHT,
    DESIGN_VARIABLES,
    FAMILY_VARIABLES,
    STAGE1_FAMILIES,
    Bound,
    Design,
    DesignVariable,
)
from gripopt.task.errors import TaskError
from gripopt.task.fields import (
    REQUIRED,
    choice,
    declared_field,
    flag,
    integer,
    quantity,
    section,
    text,
    vector,
)
from gripopt.task.load import MAX_NAME_LENGTH, load_task, path_component_problem, task_from_document
from gripopt.task.meshes import MeshData
from gripopt.task.mount import MOUNT_PRESET_DIRECTORY, MOUNT_PRESETS, read_mount
from gripopt.task.overrides import apply_override
from gripopt.task.sections import (
    AxisBounds,
    Counterbore,
    Evaluation,
    Finger,
    Grasp,
    Gripper,
    Material,
    Mount,
    MountHole,
    Objective,
    ObjectSpec,
    Optimizer,
    SMSSettings,
    Task,
    Uncertainty,
    Weights,
)
from gripopt.task.values import option_value, parse_design_values, spaced_unit
from gripopt.task.yaml_input import (
    MAX_YAML_DEPTH,
    MAX_YAML_SIZE,
    parse_yaml,
    read_input_text,
    read_yaml,
    to_yaml,
)

__all__ = [
    "COMPACTNESS_FAMILIES",
    "DEFAULT_COMPACTNESS_WEIGHT",
    "DESIGN_VARIABLES",
    "FAMILY_VARIABLES",
    "MAX_NAME_LENGTH",
    "MAX_YAML_DEPTH",
    "MAX_YAML_SIZE",
    "MOUNT_PRESETS",
    "MOUNT_PRESET_DIRECTORY",
    "REQUIRED",
    "STAGE1_FAMILIES",
    "AxisBounds",
    "Bound",
    "Counterbore",
    "Design",
    "DesignVariable",
    "Evaluation",
    "Finger",
    "Grasp",
    "Gripper",
    "Material",
    "MeshData",
    "Mount",
    "MountHole",
    "ObjectSpec",
    "Objective",
    "Optimizer",
    "SMSSettings",
    "Task",
    "TaskError",
    "Uncertainty",
    "Weights",
    "apply_override",
    "choice",
    "declared_field",
    "flag",
    "integer",
    "load_task",
    "option_value",
    "parse_design_values",
    "parse_yaml",
    "path_component_problem",
    "quantity",
    "read_input_text",
    "read_mount",
    "read_yaml",
    "section",
    "spaced_unit",
    "task_from_document",
    "text",
    "to_yaml",
    "vector",
]
