"""Loading a task: read the file, apply the overrides, validate every section and the
rules between them, load the meshes — :func:`load_task`, the one input boundary.

After it nothing downstream re-parses or re-checks units (docs/decisions.md). Also here:
:func:`path_component_problem`, the check of a name that becomes a directory of the
output root (the task's name, a variant's stem; a run id too, ``search/run.py``).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from gripopt.common.units import format_si, quoted
from gripopt.task.design import (
    COMPACTNESS_FAMILIES,
    DEFAULT_COMPACTNESS_WEIGHT,
    DESIGN_VARIABLES,
    STAGE1_FAMILIES,
    parse_design,
)
from gripopt.task.errors import TaskError
from gripopt.task.fields import check_keys, parse_section
from gripopt.task.meshes import check_primitive, load_part_mesh
from gripopt.task.mount import check_mount, read_mount
from gripopt.task.overrides import apply_override
from gripopt.task.sections import (
    TOP_LEVEL,
    Finger,
    Grasp,
    Gripper,
    Objective,
    ObjectSpec,
    Task,
    Weights,
)
from gripopt.task.yaml_input import read_yaml

#: Longest name that becomes a path component (task name, variant stem, run id).
MAX_NAME_LENGTH = 100


def load_task(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Task:
    """Read, override, convert and validate a task file.

    Parameters
    ----------
    path : str or Path
        The YAML task file.
    overrides : list of str
        ``dotted.key=value`` strings (the CLI's ``--set``), validated like the file.

    Returns
    -------
    Task
        Frozen, SI units, meshes loaded and checked.

    Raises
    ------
    TaskError
        With a message naming the file, the field path and the accepted values.
    """
    path = Path(path)
    document = read_yaml(path)
    for override in overrides:
        apply_override(document, override, path)
    return task_from_document(document, path)


def path_component_problem(text: str) -> str | None:
    """Why ``text`` cannot be one file or directory name, or None when it can.

    A task name, a variant's stem and a run id become directory names under the output
    root: none may hold a path separator, be ``.`` or ``..``, hold a control character
    or be longer than :data:`MAX_NAME_LENGTH` characters.
    """
    if not text.strip():
        return "is empty"
    if len(text) > MAX_NAME_LENGTH:
        return f"is {len(text)} characters long; at most {MAX_NAME_LENGTH} are accepted"
    if len(text.encode("utf-8", "surrogatepass")) > 255:  # NAME_MAX of the file systems
        return "is longer than 255 bytes in UTF-8, more than a file name may be"
    if any(separator in text for separator in ("/", "\\", os.sep)):
        return "contains a path separator ('/' or '\\'); it must be a file name, not a path"
    if text.strip() in (".", ".."):
        return "is '.' or '..'; it must be a file name inside the output directory"
    if any(ord(character) < 32 or ord(character) == 127 for character in text):
        return "contains a control character (a newline, tab, ...)"
    return None


def task_from_document(document: dict, path: Path) -> Task:
    """Validate a parsed task document (see :func:`load_task`)."""
    check_keys(document, list(TOP_LEVEL), "", path)
    # The name becomes a directory of the output root: checked before anything costly.
    task_name = document.get("name", path.stem)
    if not isinstance(task_name, str) or not task_name.strip():
        raise TaskError(f"{path}: name must be a non-empty string; got {quoted(task_name)}")
    problem = path_component_problem(task_name)
    if problem:
        raise TaskError(f"{path}: name {quoted(task_name)} {problem} (it names the results folder)")
    output = document.get("output", "results")
    if not isinstance(output, str) or not output.strip():
        raise TaskError(f"{path}: output must be a directory path; got {quoted(output)}")
    raw_gripper = document.get("gripper")
    if isinstance(raw_gripper, dict) and isinstance(raw_gripper.get("mount"), str):
        # The preset's or file's fields go into the resolved document: a run records the
        # holes it cut, not a name whose file may change.
        document["gripper"] = {**raw_gripper, "mount": read_mount(raw_gripper["mount"], path)}
    sections = {}
    for name, spec in TOP_LEVEL.items():
        if isinstance(spec, type):
            raw = document.get(name, {})
            if raw is None:
                raw = {}
            if name == "grasp" and raw == "auto":
                raw = {"mode": "auto"}  # `grasp: auto` is short for {mode: auto}
            extra = list(DESIGN_VARIABLES) if spec is Finger else []
            sections[name] = parse_section(spec, raw, name, path, extra_keys=extra)
    object_spec: ObjectSpec = sections["object"]
    finger: Finger = sections["finger"]
    design, free = parse_design(document.get("finger") or {}, finger.family, path)
    sections["objective"] = _default_weights(
        sections["objective"], document.get("objective"), finger.family
    )
    _check_weights(sections["objective"].weights, finger.family, path)

    base = path.parent
    part = load_part_mesh(base / object_spec.mesh, object_spec.units, "object.mesh", path)
    for i, variant in enumerate(object_spec.variants):
        problem = path_component_problem(Path(variant).stem)
        if problem:
            raise TaskError(
                f"{path}: object.variants[{i}]: the file name {quoted(Path(variant).stem)} "
                f"{problem} (it names the variant in results)"
            )
    variants = tuple(
        load_part_mesh(base / p, object_spec.units, f"object.variants[{i}]", path)
        for i, p in enumerate(object_spec.variants)
    )
    if object_spec.primitive != "none":
        check_primitive(part, object_spec.primitive, path)
    gripper: Gripper = sections["gripper"]
    if finger.family == "cutout" and design.d >= gripper.finger_thickness:
        raise TaskError(
            f"{path}: finger.d ({format_si(design.d, 'length')}) must be smaller than "
            f"gripper.finger_thickness ({format_si(gripper.finger_thickness, 'length')})"
        )
    for bound in free:
        if bound.name == "d" and bound.upper >= gripper.finger_thickness:
            raise TaskError(
                f"{path}: finger.d max ({format_si(bound.upper, 'length')}) must be smaller than "
                f"gripper.finger_thickness ({format_si(gripper.finger_thickness, 'length')})"
            )
    z_base, z_tip = -gripper.tcp_offset, gripper.finger_length - gripper.tcp_offset
    if finger.family == "cutout" and not z_base <= finger.cut_position <= z_tip:
        raise TaskError(
            f"{path}: finger.cut_position ({format_si(finger.cut_position, 'length')}) must lie "
            f"on the finger, between {format_si(z_base, 'length')} (its base: -tcp_offset) and "
            f"{format_si(z_tip, 'length')} (its tip: finger_length - tcp_offset), TCP frame"
        )

    check_mount(gripper.mount, path)

    grasp: Grasp = sections["grasp"]
    raw_grasp = document.get("grasp")
    if grasp.mode == "auto" and isinstance(raw_grasp, dict):
        stated = [k for k in ("position", "rotation") if k in raw_grasp]
        if stated:
            raise TaskError(
                f"{path}: grasp.{stated[0]} is given but grasp.mode is 'auto'; remove it, or "
                "set mode: given"
            )

    return Task(
        name=task_name,
        source=path,
        object=object_spec,
        part=part,
        variants=variants,
        gripper=gripper,
        grasp=sections["grasp"],
        uncertainty=sections["uncertainty"],
        finger=finger,
        design=design,
        free=free,
        objective=sections["objective"],
        evaluation=sections["evaluation"],
        optimizer=sections["optimizer"],
        sms=sections["sms"],
        output=Path(output),
        raw=document,
    )


def _check_weights(weights: Weights, family: str, path: Path) -> None:
    if not any(v > 0 for v in weights.as_dict().values()):
        raise TaskError(
            f"{path}: objective.weights are all zero; give at least one index (S C A W R T V K) "
            "a positive weight"
        )
    if weights.K > 0 and family not in COMPACTNESS_FAMILIES:
        raise TaskError(
            f"{path}: objective.weights.K is {weights.K:g}, but the {family!r} finger has no "
            "compactness index: K compares a part-shaped finger with SMS stage 1's most "
            f"compact feasible (B*, t*) (families {', '.join(COMPACTNESS_FAMILIES)}); set K to 0"
        )


def _default_weights(objective: Objective, raw_objective, family: str) -> Objective:
    """An SMS-family task that gives K no weight gets :data:`DEFAULT_COMPACTNESS_WEIGHT`."""
    raw_weights = (raw_objective or {}).get("weights") if isinstance(raw_objective, dict) else None
    if family not in STAGE1_FAMILIES or (isinstance(raw_weights, dict) and "K" in raw_weights):
        return objective
    weights = dataclasses.replace(objective.weights, K=DEFAULT_COMPACTNESS_WEIGHT)
    return dataclasses.replace(objective, weights=weights)
