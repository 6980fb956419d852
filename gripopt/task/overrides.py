"""The ``--set dotted.key=value`` overrides: applied to a parsed task document before it
is validated, so an override is checked exactly like the file.

A key is checked against the declared sections as it is walked (unknown keys list the
accepted ones and the closest spelling); a mapping given for a section merges into it
field by field, as a second file would be read.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from gripopt.common.units import quoted
from gripopt.task.design import DESIGN_VARIABLES
from gripopt.task.errors import TaskError
from gripopt.task.fields import did_you_mean
from gripopt.task.mount import read_mount
from gripopt.task.sections import TOP_LEVEL, Finger
from gripopt.task.yaml_input import parse_yaml


def apply_override(document: dict, override: str, path: Path) -> None:
    """Apply one ``dotted.key=value`` override in place (the value is read as YAML).

    A mapping given for a section (``--set gripper={max_force: 5 N}``) is merged into the
    section field by field, as a second file would be read: fields it does not name keep
    their values from the task file.
    """
    key, sep, value_text = override.partition("=")
    key = key.strip()
    label = f"--set {quoted(override)}"
    if not sep or not key:
        raise TaskError(f"{label}: write it as dotted.key=value, e.g. gripper.max_force='5 N'")
    try:
        value = parse_yaml(value_text, label)
    except TaskError as error:
        if "YAML syntax error" not in str(error):
            raise  # a bounded-size, depth or duplicate-key refusal stands
        value = value_text  # not YAML: the text itself, e.g. a name
    parts = key.split(".")
    for depth in range(len(parts)):
        allowed = _known_keys_at(parts[:depth])
        if allowed is not None and parts[depth] not in allowed:
            where = ".".join(parts[: depth + 1])
            if not allowed:
                parent = ".".join(parts[:depth])
                raise TaskError(f"{label}: {quoted(parent)} is a field, not a section")
            raise TaskError(
                f"{label}: unknown key {quoted(where)}{did_you_mean(parts[depth], allowed)}"
            )
    node = document
    for depth, part in enumerate(parts[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if parts[: depth + 1] == ["gripper", "mount"] and isinstance(child, str):
            # a preset or a file, named in the task: its fields are what the override edits
            child = node[part] = read_mount(child, path)
        if not isinstance(child, dict):
            raise TaskError(f"{label}: {'.'.join(parts[: depth + 1])} is not a section in {path}")
        node = child
    if (
        parts == ["gripper", "mount"]
        and isinstance(value, dict)
        and isinstance(node.get("mount"), str)
    ):
        node["mount"] = read_mount(node["mount"], path)  # a mapping merges into its fields
    _merge(node, parts, value)


def _merge(node: dict, parts: list[str], value) -> None:
    """Set the field at dotted ``parts`` (relative to ``node``'s root) to ``value``;
    a mapping given for a section is merged into it field by field, recursively through
    sub-sections. Any other value (a design variable's ``{min, max}`` too) replaces."""
    key = parts[-1]
    if isinstance(value, dict) and isinstance(node.get(key), dict) and _is_section(parts):
        for name, item in value.items():
            _merge(node[key], [*parts, str(name)], item)
    else:
        node[key] = value


def _is_section(parts: list[str]) -> bool:
    """Whether the dotted key ``parts`` names a section (a mapping of declared fields)."""
    spec = TOP_LEVEL.get(parts[0])
    for part in parts[1:]:
        if not isinstance(spec, type):
            return False
        sub = {f.name: f for f in dataclasses.fields(spec)}.get(part)
        spec = sub.metadata.get("cls") if sub is not None else None
    return isinstance(spec, type)


def _known_keys_at(parts: list[str]) -> list[str] | None:
    """The keys accepted under a dotted prefix, or None where any key is accepted."""
    if not parts:
        return list(TOP_LEVEL)
    spec = TOP_LEVEL.get(parts[0])
    if not isinstance(spec, type):
        return []
    for depth, part in enumerate(parts[1:], start=1):
        if spec is Finger and part in DESIGN_VARIABLES and depth == len(parts) - 1:
            return ["min", "max", "start"]
        sub = {f.name: f for f in dataclasses.fields(spec)}.get(part)
        if sub is None or sub.metadata.get("kind") != "section":
            return []
        spec = sub.metadata["cls"]
    keys = [f.name for f in dataclasses.fields(spec)]
    if spec is Finger:
        keys += list(DESIGN_VARIABLES)
    return keys
