"""Values given on the command line, validated like task fields: ``--design`` values
and files, any option checked against a field declaration, and ``2.4mm`` spelled as a
quantity.

One boundary for every value: a command-line value meets the same declaration, range and
message as the task field it stands for.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

from gripopt.common.units import quoted
from gripopt.task.design import DESIGN_VARIABLES, FAMILY_VARIABLES, Design
from gripopt.task.errors import TaskError
from gripopt.task.fields import did_you_mean, parse_quantity, parse_value
from gripopt.task.yaml_input import read_yaml

if TYPE_CHECKING:
    from gripopt.task.sections import Task


def parse_design_values(argument: str, task: Task, flag: str = "--design") -> Design:
    """The task's design with the values of ``--design``.

    ``argument`` is either ``d=1mm,w=2.4mm,alpha1=90deg`` or the path of a YAML file
    with a ``finger:`` section (e.g. a run's ``best.yaml``); values are validated like
    the task file's. ``flag`` names the option in messages (``baselines --cutout``).
    """
    family_variables = FAMILY_VARIABLES[task.design.family]
    if argument.endswith((".yaml", ".yml")):
        source = Path(argument)
        finger = read_yaml(source, "design file").get("finger")
        if not isinstance(finger, dict):
            raise TaskError(
                f"{source}: finger must be a mapping of design values (e.g. a run's best.yaml: "
                f"finger: {{family: cutout, d: 1 mm, ...}}); got {quoted(finger)}"
            )
        family = finger.get("family", task.design.family)
        if family != task.design.family:
            raise TaskError(
                f"{source}: finger.family is {quoted(family)} but the task's finger is "
                f"{task.design.family!r}"
            )
        raw_items = [(k, v) for k, v in finger.items() if k != "family"]
        where = str(source)
    else:
        raw_items = []
        for item in filter(None, (s.strip() for s in argument.split(","))):
            name, sep, raw = item.partition("=")
            if not sep:
                raise TaskError(
                    f"{flag} {quoted(argument)}: write name=value pairs, e.g. d=1mm,w=2.4mm"
                )
            if name.strip() in (n for n, _ in raw_items):
                raise TaskError(
                    f"{flag} {quoted(argument)}: {quoted(name.strip())} is given twice; "
                    "give each variable once"
                )
            raw_items.append((name.strip(), spaced_unit(raw.strip())))
        where = flag
    values = {}
    for name, raw in raw_items:
        if name not in family_variables:
            raise TaskError(
                f"{where}: {quoted(name)} is not a variable of the {task.design.family!r} family"
                f"{did_you_mean(str(name), list(family_variables))}"
            )
        variable = DESIGN_VARIABLES[name]
        meta = dict(dimension=variable.dimension, lower=variable.lower, upper=variable.upper)
        values[name] = parse_quantity(raw, meta, f"{where} {name}", task.source)
    design = task.design.with_values(values)
    if design.family == "cutout" and design.d >= task.gripper.finger_thickness:
        raise TaskError(f"{where}: d must be smaller than the finger thickness")
    return design


_COMMAND_LINE = "command line"


def option_value(flag: str, value, declaration: dataclasses.Field):
    """Validate a command-line value against a field declaration, like a task field.

    One boundary for every value: ``--seed`` is checked by the declaration of
    ``evaluation.seed`` (``declared_field(Evaluation, "seed")``), and an option with no
    task field declares its own range the same way (``integer(40, 1, 500)``).

    Parameters
    ----------
    flag : str
        The option, e.g. ``"--seed"``; it names the value in the message.
    value
        The value as parsed (None passes through: the option was not given).
    declaration : dataclasses.Field
        A field made by :func:`integer`, :func:`quantity`, :func:`choice`, ...

    Raises
    ------
    TaskError
        ``"--seed must be in the range [0, 4294967295]; got -1"``.
    """
    if value is None:
        return None
    try:
        return parse_value(declaration.metadata, value, flag, _COMMAND_LINE)
    except TaskError as error:
        raise TaskError(str(error).removeprefix(f"{_COMMAND_LINE}: ")) from None


def spaced_unit(raw: str) -> str | float:
    """``"2.4mm"`` → ``"2.4 mm"`` (command-line values); plain numbers stay numbers."""
    try:
        return float(raw)
    except ValueError:
        pass
    index = len(raw)
    while index > 0 and not (raw[index - 1].isdigit() or raw[index - 1] == "."):
        index -= 1
    return f"{raw[:index]} {raw[index:]}"
