"""The jaw interface as a task names it: the mount presets, a mount read from a preset
or a YAML file, and the rules a mount must follow whatever the finger (docs/mount.md).

A named mount is read into its fields before the ``gripper`` section is validated (and
before an override edits it), so a run records the holes it cut, not a name whose file
may change.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from gripopt.common.units import format_si, quoted
from gripopt.task.errors import TaskError
from gripopt.task.fields import did_you_mean
from gripopt.task.yaml_input import read_yaml

if TYPE_CHECKING:
    from gripopt.task.sections import Mount

#: The directory of the mount presets (``gripper.mount: generic_m5``), YAML files.
MOUNT_PRESET_DIRECTORY = Path(__file__).resolve().parents[1] / "mounts"
#: The names of the mount presets.
MOUNT_PRESETS = tuple(sorted(p.stem for p in MOUNT_PRESET_DIRECTORY.glob("*.yaml")))


def read_mount(name: str, path: Path) -> dict:
    """The mapping of a mount named in a task: a preset (:data:`MOUNT_PRESETS`) or a YAML
    file (``.yaml``/``.yml``, relative to the task file) holding the mount's fields."""
    if name.endswith((".yaml", ".yml")):
        # Relative to the task file, as every path a task names; a file named on the
        # command line (--set) may also sit in the working directory.
        source = path.parent / name
        if not source.exists() and Path(name).exists():
            source = Path(name)
        what = "mount file"
    elif name in MOUNT_PRESETS:
        source = MOUNT_PRESET_DIRECTORY / f"{name}.yaml"
        what = "mount preset"
    else:
        raise TaskError(
            f"{path}: gripper.mount {quoted(name)} is neither a preset nor a YAML file"
            f"{did_you_mean(name, list(MOUNT_PRESETS))}; give a preset, a path ending in "
            ".yaml (relative to the task file) or the mapping itself"
        )
    mount = read_yaml(source, what)
    if not isinstance(mount.get("holes", []), list) or "mount" in mount:
        raise TaskError(
            f"{source}: a {what} holds the fields of gripper.mount (axis, origin, holes, "
            "pins) at its top level"
        )
    return mount


def check_mount(mount: Mount, path: Path) -> None:
    """What a mount must say whatever the finger: a blind depth where a through hole
    makes no sense, counterbores wider than their holes and on through holes only."""
    for kind in ("holes", "pins"):
        for i, hole in enumerate(getattr(mount, kind)):
            where = f"gripper.mount.{kind}[{i}]"
            bore = hole.counterbore
            if mount.axis == "z" and hole.depth is None:
                raise TaskError(
                    f"{path}: {where}: a hole along z (into the finger's base end) needs its "
                    "depth; give depth, e.g. 12 mm"
                )
            if (bore.diameter > 0) != (bore.depth > 0):
                raise TaskError(
                    f"{path}: {where}.counterbore needs both diameter and depth (or neither)"
                )
            if bore.diameter > 0 and hole.depth is not None:
                raise TaskError(
                    f"{path}: {where}: a counterbore sits at a through hole's head end; this "
                    "hole is blind (depth given): remove the counterbore or the depth"
                )
            if 0 < bore.diameter <= hole.diameter:
                raise TaskError(
                    f"{path}: {where}.counterbore.diameter "
                    f"({format_si(bore.diameter, 'length')}) must be larger than the hole's "
                    f"({format_si(hole.diameter, 'length')})"
                )
