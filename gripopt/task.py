"""Task files: the one input boundary.

``load_task(path) -> Task`` reads a YAML task file, applies ``--set`` overrides,
converts every quantity to SI and validates it. After it nothing downstream re-parses
or re-checks units (docs/decisions.md–2).

Every field is declared once, as a field of the frozen dataclasses below, with its
dimension, default, accepted range and help text in the field's metadata. That one
declaration drives parsing, validation, the error messages and (for the finger's
design variables) the optimizer bounds.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from gripopt.common.errors import GripoptError
from gripopt.common.files import (
    MAX_INPUT_BYTES,
    MAX_MESH_BYTES,
    InputFileError,
    input_file_problem,
    read_text_file,
)
from gripopt.common.units import UnitError, format_si, quoted, to_si

REQUIRED = object()  # sentinel default: the field must be given

#: The directory of the mount presets (``gripper.mount: generic_m5``), YAML files.
MOUNT_PRESET_DIRECTORY = Path(__file__).resolve().parent / "mounts"
#: The names of the mount presets.
MOUNT_PRESETS = tuple(sorted(p.stem for p in MOUNT_PRESET_DIRECTORY.glob("*.yaml")))


class TaskError(GripoptError, ValueError):
    """A task file (or an override) is invalid. The message names file and field."""


# ---------------------------------------------------------------------------------------
# Field declarations


def quantity(dimension, default, lower=None, upper=None, help="", lower_open=False,
             allows_auto=False):
    """A physical quantity: a number (SI) or a string with a unit.

    ``allows_auto``: the value may also be ``auto`` (stored as None: gripopt estimates it).
    """
    return field(
        default=default,
        metadata=dict(
            kind="quantity",
            dimension=dimension,
            lower=lower,
            upper=upper,
            lower_open=lower_open,
            allows_auto=allows_auto,
            help=help,
        ),
    )


def integer(default, lower=None, upper=None, help=""):
    return field(
        default=default, metadata=dict(kind="integer", lower=lower, upper=upper, help=help)
    )


def choice(default, choices, help=""):
    return field(default=default, metadata=dict(kind="choice", choices=tuple(choices), help=help))


def flag(default, help=""):
    """A yes/no switch: YAML true or false."""
    return field(default=default, metadata=dict(kind="flag", help=help))


def text(default, help=""):
    return field(default=default, metadata=dict(kind="text", help=help))


def vector(dimension, default, help=""):
    return field(default=default, metadata=dict(kind="vector", dimension=dimension, n=3, help=help))


def section(cls, help=""):
    return field(default_factory=cls, metadata=dict(kind="section", cls=cls, help=help))


# ---------------------------------------------------------------------------------------
# Design variables (docs/concepts.md): declared once, used by validation and the optimizer.


@dataclass(frozen=True)
class DesignVariable:
    """One design variable of the finger: name, dimension, bounds and default (SI)."""

    name: str
    dimension: str
    lower: float
    upper: float
    default: float
    help: str


DESIGN_VARIABLES = {
    v.name: v
    for v in (
        DesignVariable("B", "length", 0.005, 0.1, 0.025, "finger width along y"),
        DesignVariable(
            "t", "length", 0.0, 0.03, 0.005, "immersion depth of the part in the finger"
        ),
        DesignVariable("d", "length", 0.0, 0.01, 0.0, "cutout depth"),
        DesignVariable("w", "length", 0.0, 0.01, 0.0, "cutout width (slot bottom)"),
        DesignVariable(
            "alpha1", "angle", 0.0, math.pi, math.pi / 2, "cutout wall 1 angle (base side)"
        ),
        DesignVariable(
            "alpha2", "angle", 0.0, math.pi, math.pi / 2, "cutout wall 2 angle (tip side)"
        ),
    )
}

#: Free variables of each finger family, in the order the coordinate search visits them.
FAMILY_VARIABLES = {
    "flat": ("B",),
    "cutout": ("d", "w", "alpha1", "alpha2", "B"),
    "nominal_cut": ("B", "t"),
    "sms": ("B", "t"),
    "sms_cutout": ("B", "t", "d", "w", "alpha1", "alpha2"),
}

#: Families whose fingers come from SMS stage 1 (envelope, (B*, t*) selection).
STAGE1_FAMILIES = ("sms", "sms_cutout")

#: Families with a compactness index K: measured against stage 1's (B*, t*), so defined
#: for the part-shaped families only (nominal_cut is compared with the SMS selection).
COMPACTNESS_FAMILIES = ("nominal_cut", *STAGE1_FAMILIES)

#: Weight of K when an SMS-family task gives none: as S and W (cutout paper, Table 2),
#: a tie-breaker that prefers the compact finger among designs that align equally well,
#: never enough to trade alignment A (weight 1) for size.
DEFAULT_COMPACTNESS_WEIGHT = 0.1


@dataclass(frozen=True)
class Design:
    """A finger design: the family and the full design vector x = (B, t, d, w, α1, α2), SI."""

    family: str
    B: float = DESIGN_VARIABLES["B"].default
    t: float = DESIGN_VARIABLES["t"].default
    d: float = DESIGN_VARIABLES["d"].default
    w: float = DESIGN_VARIABLES["w"].default
    alpha1: float = DESIGN_VARIABLES["alpha1"].default
    alpha2: float = DESIGN_VARIABLES["alpha2"].default

    def values(self) -> dict[str, float]:
        """The variables that the family uses, by name."""
        return {name: getattr(self, name) for name in FAMILY_VARIABLES[self.family]}

    def with_values(self, values: dict[str, float]) -> Design:
        return dataclasses.replace(self, **values)

    def describe(self) -> str:
        """``d=1 mm, w=2.4 mm, ...`` — the syntax ``--design`` accepts."""
        return ", ".join(
            f"{name}={format_si(value, DESIGN_VARIABLES[name].dimension).replace(' ', '')}"
            for name, value in self.values().items()
        )


@dataclass(frozen=True)
class Bound:
    """A free design variable with its search bounds (SI)."""

    name: str
    lower: float
    upper: float


# ---------------------------------------------------------------------------------------
# Task sections


@dataclass(frozen=True)
class Material:
    youngs_modulus: float = quantity(
        "pressure",
        1.7e9,
        1e6,
        1e12,
        "finger material Young's modulus (PA12 ≈ 1.7 GPa)",
        lower_open=True,
    )
    stress_limit: float = quantity(
        "pressure",
        25e6,
        0.0,
        1e10,
        "allowed bending stress of the finger material",
        lower_open=True,
    )
    poisson_ratio: float = quantity(
        "dimensionless", 0.4, 0.0, 0.5, "finger material Poisson's ratio (contact patch)"
    )
    density: float = quantity(
        "density", 1010.0, 0.0, 25000.0,
        "finger material density, for the printed fingers' mass (PA12 ≈ 1.01 g/cm^3)",
        lower_open=True,
    )


@dataclass(frozen=True)
class Counterbore:
    """A counterbore at a through hole's head end (the face opposite the jaw)."""

    diameter: float = quantity("length", 0.0, 0.0, 0.2, "counterbore diameter (0: none)")
    depth: float = quantity("length", 0.0, 0.0, 0.2, "counterbore depth")


@dataclass(frozen=True)
class MountHole:
    """One hole of the jaw interface (docs/mount.md): a bolt hole or a locating-pin hole."""

    at: tuple = field(
        default=REQUIRED,
        metadata=dict(
            kind="vector", dimension="length", n=2,
            help="position in the plane normal to the axis (axis x: y, z; axis z: x, y)",
        ),
    )
    diameter: float = quantity("length", REQUIRED, 0.0, 0.1, "hole diameter", lower_open=True)
    depth: float | None = quantity(
        "length", None, 0.0, 1.0,
        "blind depth from the jaw face (omitted: through the finger)", lower_open=True,
    )
    counterbore: Counterbore = section(Counterbore, "a counterbore at the head end")


@dataclass(frozen=True)
class Mount:
    """The jaw interface cut into both fingers (docs/mount.md); no holes: no mount."""

    axis: str = choice(
        "x", ("x", "z"),
        "hole axis in the finger frame: x (through the finger, closing direction; the jaw "
        "against its outer face) or z (into its base end, the jaw at the base)",
    )
    origin: str = choice(
        "tcp", ("tcp", "base"),
        "where the positions are measured from: the TCP (the finger frame) or, along z, "
        "the finger's base end",
    )
    holes: tuple = field(
        default=(), metadata=dict(kind="list", cls=MountHole, help="bolt holes")
    )
    pins: tuple = field(
        default=(), metadata=dict(kind="list", cls=MountHole, help="locating-pin holes")
    )

    @property
    def is_empty(self) -> bool:
        return not (self.holes or self.pins)


@dataclass(frozen=True)
class Gripper:
    stroke: float = quantity("length", 0.05, 1e-3, 1.0, "total opening of the two fingers")
    max_force: float = quantity("force", 50.0, 0.0, 1e4, "grip force limit of the finger drive")
    closing_speed: float = quantity(
        "speed", 0.05, 0.0, 2.0, "closing speed of each finger", lower_open=True
    )
    finger_length: float = quantity("length", 0.1, 0.005, 1.0, "finger length along z")
    finger_thickness: float = quantity("length", 0.02, 0.001, 0.2, "finger thickness along x")
    tcp_offset: float = quantity(
        "length", 0.075, 0.0, 1.0, "distance from the finger base to the TCP along z"
    )
    mount: Mount = section(
        Mount,
        "the jaw interface cut into both fingers: a mapping, a preset name "
        f"({', '.join(MOUNT_PRESETS)}) or a YAML file",
    )
    min_wall: float = quantity(
        "length", 1.5e-3, 0.0, 0.05, "thinnest printable wall around holes and cutouts",
        lower_open=True,
    )


@dataclass(frozen=True)
class ObjectSpec:
    mesh: str = text(
        REQUIRED,
        "part mesh (STL/OBJ/PLY, or a URDF: its first collision geometry), relative to the "
        "task file",
    )
    units: str = choice(REQUIRED, ("mm", "m"), "length unit of the mesh files")
    primitive: str = choice(
        "none",
        ("none", "box", "cylinder", "sphere"),
        "simulate the part as this exact primitive fitted to the mesh (cylinder axis = mesh z)",
    )
    mass: float = quantity("mass", REQUIRED, 0.0, 100.0, "mass of the part", lower_open=True)
    friction: float = quantity("dimensionless", 0.5, 0.0, 5.0, "friction coefficient finger–part")
    support_friction: float = quantity(
        "dimensionless", 0.5, 0.0, 5.0, "friction coefficient part–support"
    )
    contact_patch_radius: float | None = quantity(
        "length",
        None,
        0.0,
        0.05,
        "radius of the finger–part contact patch (torsional friction); 'auto' = Hertz "
        "estimate at the grip force",
        lower_open=True,
        allows_auto=True,
    )
    youngs_modulus: float = quantity(
        "pressure", 200e9, 1e6, 1e13, "part material Young's modulus (contact patch)",
        lower_open=True,
    )
    poisson_ratio: float = quantity(
        "dimensionless", 0.3, 0.0, 0.5, "part material Poisson's ratio (contact patch)"
    )
    variants: tuple = field(
        default=(),
        metadata=dict(kind="paths", help="worn or damaged variants of the part (meshes)"),
    )


@dataclass(frozen=True)
class Grasp:
    mode: str = choice(
        "given", ("given", "auto"), "'auto' plans the grasp (gripopt plan) instead of stating it"
    )
    planning_step: float = quantity(
        "length",
        1e-3,
        0.0,
        0.1,
        "grid step of grasp planning (the robot's repeatability)",
        lower_open=True,
    )
    position: tuple = vector("length", (0.0, 0.0, 0.0), "part origin in the TCP frame")
    rotation: tuple = vector(
        "angle", (0.0, 0.0, 0.0), "part orientation in the TCP frame, XYZ fixed-axis angles"
    )
    support: str = choice(
        "none", ("none", "table"), "a table behind the part (at its far side along z)"
    )
    planning_seed: int = integer(
        0, 0, 2**32 - 1, "seed of grasp planning (grasp: auto); the trial set has its own"
    )


@dataclass(frozen=True)
class AxisBounds:
    x: float = quantity("length", 0.0, 0.0, 0.05)
    y: float = quantity("length", 0.0, 0.0, 0.05)
    z: float = quantity("length", 0.0, 0.0, 0.05)
    Rx: float = quantity("angle", 0.0, 0.0, math.pi / 2)
    Ry: float = quantity("angle", 0.0, 0.0, math.pi / 2)
    Rz: float = quantity("angle", 0.0, 0.0, math.pi / 2)

    def as_array(self) -> np.ndarray:
        """(6,) bounds in the order x, y, z, Rx, Ry, Rz (m, rad)."""
        return np.array([self.x, self.y, self.z, self.Rx, self.Ry, self.Rz])


@dataclass(frozen=True)
class Uncertainty:
    generator: str = choice(
        "sobol", ("sobol", "random", "sweep", "factorial"), "how perturbations are drawn"
    )
    distribution: str = choice(
        "uniform",
        ("uniform", "gaussian"),
        "uniform ±bound, or Gaussian with σ = bound (truncated at 3σ)",
    )
    bounds: AxisBounds = section(AxisBounds, "half-range (uniform) or σ (Gaussian) per axis")
    sweep_points: int = integer(11, 2, 1001, "offsets per axis for the sweep generator")
    robustness_scale: float = quantity(
        "dimensionless",
        2.0,
        0.0,
        100.0,
        "perturbation scale of the robustness trial set",
        lower_open=True,
    )


@dataclass(frozen=True)
class Finger:
    family: str = choice("cutout", tuple(FAMILY_VARIABLES), "finger family")
    cut_position: float = quantity("length", 0.0, -1.0, 1.0, "z of the cutout centre, TCP frame")
    material: Material = section(Material)
    # The design variables (B, t, d, w, alpha1, alpha2) are parsed by _parse_design.


@dataclass(frozen=True)
class Weights:
    S: float = quantity("dimensionless", 0.1, 0.0, 1e6)
    C: float = quantity("dimensionless", 0.0, 0.0, 1e6)
    A: float = quantity("dimensionless", 1.0, 0.0, 1e6)
    W: float = quantity("dimensionless", 0.1, 0.0, 1e6)
    R: float = quantity("dimensionless", 0.0, 0.0, 1e6)
    T: float = quantity("dimensionless", 0.01, 0.0, 1e6)
    V: float = quantity("dimensionless", 0.01, 0.0, 1e6)
    K: float = quantity("dimensionless", 0.0, 0.0, 1e6)

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Objective:
    weights: Weights = section(Weights, "weights of the quality indices (cutout paper, Table 2)")
    volume_limit: float = quantity(
        "volume", 200e-6, 0.0, 1.0, "finger volume at which V reaches 0", lower_open=True
    )
    wrench_model: str = choice(
        "soft_finger",
        ("soft_finger", "point"),
        "contact model of W: soft finger (torsional friction of the contact patch) or "
        "point contacts",
    )


@dataclass(frozen=True)
class Evaluation:
    n_trials: int = integer(40, 1, 100000, "perturbed trials per variant")
    seed: int = integer(0, 0, 2**32 - 1, "seed of the trial set")
    timestep: float = quantity("time", 1e-3, 1e-5, 1e-2, "simulation step", lower_open=True)
    solver_iterations: int = integer(50, 1, 1000, "constraint solver iterations per step")
    engine: str = choice(
        "pybullet",
        ("pybullet", "mujoco"),
        "physics engine of the trials: pybullet (the project's) or mujoco (second opinion)",
    )
    lift_distance: float = quantity("length", 0.05, 0.0, 1.0, "lift after closing")
    lift_speed: float = quantity("speed", 0.1, 0.0, 5.0, "lift speed", lower_open=True)
    acceleration: float = quantity(
        "acceleration", 2.0, 0.0, 1000.0, "ramp of the lift speed", lower_open=True
    )
    motion_distance: float = quantity(
        "length", 0.3, 0.0, 5.0, "linear move after lifting, then back (SMS paper: 300 mm)"
    )
    motion_speed: float = quantity(
        "speed",
        7.0 / 60.0,
        0.0,
        10.0,
        "speed of the move (SMS paper: 7000 mm/min)",
        lower_open=True,
    )
    motion_acceleration: float = quantity(
        "acceleration", 10.0, 0.0, 1000.0, "acceleration and braking of the move", lower_open=True
    )
    hold_time: float = quantity("time", 0.2, 0.0, 60.0, "hold at the end")
    skip_cruise: bool = flag(
        True,
        "cut a constant-speed cruise short once the part rests relative to the fingers "
        "(exact: the gripper frame is inertial there; ramps are always simulated)",
    )
    drop_distance: float = quantity(
        "length", 0.01, 0.0, 1.0, "slip relative to the fingers counted as a drop", lower_open=True
    )
    position_tolerance: float = quantity(
        "length",
        1e-3,
        0.0,
        1.0,
        "final-pose position deviation counted as misaligned",
        lower_open=True,
    )
    angle_tolerance: float = quantity(
        "angle",
        math.radians(5.0),
        0.0,
        math.pi,
        "final-pose angle deviation counted as misaligned",
        lower_open=True,
    )
    coverage_position_radius: float = quantity(
        "length", 1e-3, 0.0, 1.0, "approach poses closer than this merge (C index)", lower_open=True
    )
    coverage_angle_radius: float = quantity(
        "angle",
        math.radians(15.0),
        0.0,
        math.pi,
        "approach poses closer than this merge (C index)",
        lower_open=True,
    )


@dataclass(frozen=True)
class Optimizer:
    method: str = choice(
        "auto", ("auto", "coordinate", "nelder-mead", "differential-evolution"),
        "search method (auto: screen, race on more trials, refine, call ties)",
    )
    n_points: int = integer(5, 2, 101, "grid points per slice (coordinate search)")
    max_passes: int = integer(2, 1, 20, "passes over all variables (coordinate search)")
    refine: int = integer(0, 0, 10, "shrinking refinement rounds around the optimum")
    max_evaluations: int = integer(60, 1, 100000, "evaluation budget (nelder-mead, DE)")
    budget: int = integer(
        0, 0, 10**8, "trials the auto search may use (0: 24 designs' worth of the trial set)"
    )


@dataclass(frozen=True)
class SMSSettings:
    """Stage 1 of uncertainty-aware fingers (SMS paper §3.2–3.4, docs/concepts.md)."""

    holding_force: float = quantity(
        "force", 20.0, 0.0, 1e4, "required holding force F_H", lower_open=True
    )
    allowable_pressure: float = quantity(
        "pressure",
        0.1e6,
        0.0,
        1e9,
        "allowable contact pressure of the insert p_allow",
        lower_open=True,
    )
    insert_youngs_modulus: float = quantity(
        "pressure", 10e6, 0.0, 1e10, "Young's modulus of the compliant insert", lower_open=True
    )
    insert_thickness: float = quantity(
        "length", 3e-3, 0.0, 0.05, "insert thickness b", lower_open=True
    )
    stiffness_ratio: float = quantity(
        "dimensionless", 2.0, 0.0, 100.0, "k_finger / k_insert, α of eq. 4", lower_open=True
    )
    insert_damping_ratio: float = quantity(
        "dimensionless", 1.0, 0.0, 10.0, "damping ratio of the insert's contacts"
    )
    safety_offset: float = quantity("length", 2e-3, 0.0, 0.1, "clearance to the support plane")
    alignment_tolerance: float = quantity(
        "length",
        2e-3,
        0.0,
        0.1,
        "largest offset of the two contact patches' centroids",
        lower_open=True,
    )
    print_resolution: float = quantity(
        "length", 0.4e-3, 0.0, 0.01, "slivers thinner than this are removed", lower_open=True
    )
    grid_points: int = integer(12, 2, 200, "grid points per axis of the (B, t) sweep")


@dataclass(frozen=True, eq=False)
class MeshData:
    """A closed triangle mesh, already scaled to metres."""

    path: Path
    vertices: np.ndarray  # (n, 3) float, m
    faces: np.ndarray  # (m, 3) int
    repair: str = ""  # what was repaired to make the file a closed volume ("" if nothing)


@dataclass(frozen=True, eq=False)
class Task:
    """A validated task, everything in SI units."""

    name: str
    source: Path
    object: ObjectSpec
    part: MeshData
    variants: tuple[MeshData, ...]
    gripper: Gripper
    grasp: Grasp
    uncertainty: Uncertainty
    finger: Finger
    design: Design
    free: tuple[Bound, ...]
    objective: Objective
    evaluation: Evaluation
    optimizer: Optimizer
    sms: SMSSettings
    output: Path
    raw: dict  # the task document after overrides, for task.resolved.yaml

    def __getstate__(self) -> dict:
        # What a job keeps on the task (its finger builder, with every finger built) is
        # not the task: a worker that unpickles the task builds its own.
        return {k: v for k, v in self.__dict__.items() if not k.startswith("_")}

    @property
    def notes(self) -> tuple[str, ...]:
        """What loading changed that the user should know: the part's and the variants'
        mesh repairs."""
        return tuple(mesh.repair for mesh in (self.part, *self.variants) if mesh.repair)

    def with_engine(self, engine: str) -> Task:
        """This task on another physics engine (``evaluation.engine``), as if the file
        said so: its resolved document says it too."""
        accepted = declared_field(Evaluation, "engine").metadata["choices"]
        if engine not in accepted:
            raise TaskError(f"{self.source}: evaluation.engine must be one of "
                            f"{', '.join(accepted)}; got {engine!r}")
        raw = {**self.raw, "evaluation": {**(self.raw.get("evaluation") or {}), "engine": engine}}
        evaluation = dataclasses.replace(self.evaluation, engine=engine)
        return dataclasses.replace(self, evaluation=evaluation, raw=raw)


_TOP_LEVEL = {
    "name": "task name (default: the file name)",
    "object": ObjectSpec,
    "gripper": Gripper,
    "grasp": Grasp,
    "uncertainty": Uncertainty,
    "finger": Finger,
    "objective": Objective,
    "evaluation": Evaluation,
    "optimizer": Optimizer,
    "sms": SMSSettings,
    "output": "output root directory, relative to the working directory (default: results)",
}


# ---------------------------------------------------------------------------------------
# Loading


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


#: Deepest nesting of mappings and lists accepted in a YAML document.
MAX_YAML_DEPTH = 50
#: Largest YAML document accepted after expanding its aliases, in nodes plus scalar
#: characters: a "billion laughs" file of a few hundred bytes expands to 10^9 nodes.
MAX_YAML_SIZE = MAX_INPUT_BYTES
#: Longest name that becomes a path component (task name, variant stem, run id).
MAX_NAME_LENGTH = 100


def read_input_text(path: str | Path, what: str = "file", max_bytes: int = MAX_INPUT_BYTES) -> str:
    """:func:`~gripopt.common.files.read_text_file`, its problems as :class:`TaskError`."""
    try:
        return read_text_file(path, what, max_bytes)
    except InputFileError as error:
        raise TaskError(str(error)) from None


def read_yaml(path: Path, what: str = "task file") -> dict:
    """Parse a YAML mapping, turning every failure into a :class:`TaskError`."""
    document = parse_yaml(read_input_text(path, what), str(path))
    if not isinstance(document, dict):
        sections = "object, gripper, ..." if what == "task file" else "finger: ..."
        raise TaskError(f"{path}: a {what} must be a mapping of sections ({sections})")
    return document


class _YAMLProblem(Exception):
    """Raised inside the loader; :func:`parse_yaml` turns it into a TaskError."""


class _TaskLoader(yaml.SafeLoader):
    """The safe loader with bounded nesting (its composer recurses once per level)."""

    def __init__(self, stream):
        super().__init__(stream)
        self.depth = 0

    def compose_node(self, parent, index):
        self.depth += 1
        try:
            if self.depth > MAX_YAML_DEPTH:
                mark = self.peek_event().start_mark
                raise _YAMLProblem(
                    f"nesting deeper than {MAX_YAML_DEPTH} levels at line {mark.line + 1}"
                )
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


def parse_yaml(text: str, source: str):
    """Parse one YAML document with the checks a task file needs.

    Beyond :func:`yaml.safe_load`: nesting is at most :data:`MAX_YAML_DEPTH` deep; the
    document expanded (aliases counted every time they are used) is at most
    :data:`MAX_YAML_SIZE` nodes plus scalar characters, so a "billion laughs" is refused
    before anything expands it; a key given twice in one mapping (a section twice, too)
    is an error naming both lines.

    Parameters
    ----------
    text : str
    source : str
        What ``text`` came from, the prefix of every message (a path, ``--set KEY``).

    Raises
    ------
    TaskError
    """
    loader = _TaskLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_node(node, {}, set(), ())
        return loader.construct_document(node)
    except _YAMLProblem as problem:
        raise TaskError(f"{source}: {problem}") from None
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        raise TaskError(f"{source}: YAML syntax error at {where}: {error.problem}") from None
    except yaml.YAMLError as error:
        raise TaskError(f"{source}: YAML syntax error: {quoted(str(error))}") from None
    except (ValueError, OverflowError, TypeError) as error:
        # the constructors of int, float and timestamp raise these for values such as
        # an integer of 5000 digits or the date 2001-13-45
        raise TaskError(f"{source}: a value cannot be read: {quoted(str(error))}") from None
    finally:
        loader.dispose()


def _check_node(node, seen: dict, active: set, keys: tuple) -> tuple[int, int]:
    """Expanded size and depth of ``node``, memoized by identity (an alias is the same
    node object as its anchor, visited once); refuses cycles, duplicate keys, and sizes
    or depths past the bounds — also when aliases nest values inside one another."""
    identity = id(node)
    if identity in seen:
        return seen[identity]
    if identity in active:
        raise _YAMLProblem(
            f"an alias at line {node.start_mark.line + 1} refers to itself (a recursive value)"
        )
    active.add(identity)
    if isinstance(node, yaml.ScalarNode):
        size, depth = 1 + len(node.value), 0
    elif isinstance(node, yaml.SequenceNode):
        children = [_check_node(child, seen, active, keys) for child in node.value]
        size = 1 + sum(s for s, _ in children)
        depth = 1 + max((d for _, d in children), default=0)
    else:
        size, depth = 1, 1
        first_lines = {}
        for key_node, value_node in node.value:
            key_size, _ = _check_node(key_node, seen, active, keys)
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            if key is not None and key != "<<":
                line = key_node.start_mark.line + 1
                if key in first_lines:
                    where = ".".join((*keys, str(key)))
                    raise _YAMLProblem(
                        f"key {quoted(where)} is given twice, at line {first_lines[key]} "
                        f"and at line {line}; keep one"
                    )
                first_lines[key] = line
            child_keys = (*keys, str(key)) if key is not None else keys
            value_size, value_depth = _check_node(value_node, seen, active, child_keys)
            size += key_size + value_size
            depth = max(depth, 1 + value_depth)
    active.discard(identity)
    if size > MAX_YAML_SIZE:
        raise _YAMLProblem(
            f"the document expands to more than {MAX_YAML_SIZE} nodes and characters "
            f"(aliases at line {node.start_mark.line + 1} repeat a value too often); "
            "write the values out"
        )
    if depth > MAX_YAML_DEPTH:
        raise _YAMLProblem(
            f"nesting deeper than {MAX_YAML_DEPTH} levels at line {node.start_mark.line + 1} "
            "(aliases nest values inside one another)"
        )
    seen[identity] = (size, depth)
    return size, depth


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
                f"{label}: unknown key {quoted(where)}{_did_you_mean(parts[depth], allowed)}"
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
    if parts == ["gripper", "mount"] and isinstance(value, dict) \
            and isinstance(node.get("mount"), str):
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
    spec = _TOP_LEVEL.get(parts[0])
    for part in parts[1:]:
        if not isinstance(spec, type):
            return False
        sub = {f.name: f for f in dataclasses.fields(spec)}.get(part)
        spec = sub.metadata.get("cls") if sub is not None else None
    return isinstance(spec, type)


def _known_keys_at(parts: list[str]) -> list[str] | None:
    """The keys accepted under a dotted prefix, or None where any key is accepted."""
    if not parts:
        return list(_TOP_LEVEL)
    spec = _TOP_LEVEL.get(parts[0])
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


def task_from_document(document: dict, path: Path) -> Task:
    """Validate a parsed task document (see :func:`load_task`)."""
    _check_keys(document, list(_TOP_LEVEL), "", path)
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
    for name, spec in _TOP_LEVEL.items():
        if isinstance(spec, type):
            raw = document.get(name, {})
            if raw is None:
                raw = {}
            if name == "grasp" and raw == "auto":
                raw = {"mode": "auto"}  # `grasp: auto` is short for {mode: auto}
            extra = list(DESIGN_VARIABLES) if spec is Finger else []
            sections[name] = _parse_section(spec, raw, name, path, extra_keys=extra)
    object_spec: ObjectSpec = sections["object"]
    finger: Finger = sections["finger"]
    design, free = _parse_design(document.get("finger") or {}, finger.family, path)
    sections["objective"] = _default_weights(
        sections["objective"], document.get("objective"), finger.family
    )
    _check_weights(sections["objective"].weights, finger.family, path)

    base = path.parent
    part = _load_part_mesh(base / object_spec.mesh, object_spec.units, "object.mesh", path)
    for i, variant in enumerate(object_spec.variants):
        problem = path_component_problem(Path(variant).stem)
        if problem:
            raise TaskError(
                f"{path}: object.variants[{i}]: the file name {quoted(Path(variant).stem)} "
                f"{problem} (it names the variant in results)"
            )
    variants = tuple(
        _load_part_mesh(base / p, object_spec.units, f"object.variants[{i}]", path)
        for i, p in enumerate(object_spec.variants)
    )
    if object_spec.primitive != "none":
        _check_primitive(part, object_spec.primitive, path)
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

    _check_mount(gripper.mount, path)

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
            f"{_did_you_mean(name, list(MOUNT_PRESETS))}; give a preset, a path ending in "
            ".yaml (relative to the task file) or the mapping itself"
        )
    mount = read_yaml(source, what)
    if not isinstance(mount.get("holes", []), list) or "mount" in mount:
        raise TaskError(
            f"{source}: a {what} holds the fields of gripper.mount (axis, origin, holes, "
            "pins) at its top level"
        )
    return mount


def _check_mount(mount: Mount, path: Path) -> None:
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


def _did_you_mean(key: str, allowed: list[str]) -> str:
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6) if len(key) <= 100 else []
    hint = f" — did you mean {close[0]!r}?" if close else ""
    return f"{hint} (accepted: {', '.join(allowed)})"


def _check_keys(raw: dict, allowed: list[str], prefix: str, path: Path) -> None:
    for key in raw:
        if key not in allowed:
            where = f"{prefix}{key}"
            raise TaskError(
                f"{path}: unknown key {quoted(where)}{_did_you_mean(str(key), allowed)}"
            )


def _parse_section(cls, raw, prefix: str, path: Path, extra_keys=()):
    if not isinstance(raw, dict):
        raise TaskError(f"{path}: {prefix} must be a mapping of fields; got {quoted(raw)}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    _check_keys(raw, list(fields) + list(extra_keys), f"{prefix}.", path)
    values = {}
    for name, f in fields.items():
        where = f"{prefix}.{name}"
        if name in raw:
            values[name] = _parse_value(f.metadata, raw[name], where, path)
        elif f.metadata["kind"] == "section":
            values[name] = f.metadata["cls"]()
        elif f.default is REQUIRED:
            raise TaskError(
                f"{path}: missing required field {quoted(where)} ({f.metadata['help']})"
            )
    return cls(**values)


def _parse_value(meta: dict, value: Any, where: str, path: Path):
    kind = meta["kind"]
    if kind == "section":
        return _parse_section(meta["cls"], value if value is not None else {}, where, path)
    if kind == "quantity":
        return _parse_quantity(value, meta, where, path)
    if kind == "integer":
        if isinstance(value, bool) or not isinstance(value, int):
            raise TaskError(f"{path}: {where} must be an integer; got {quoted(value)}")
        _check_range(value, meta, where, path, str)
        return value
    if kind == "choice":
        if value not in meta["choices"]:
            accepted = ", ".join(repr(c) for c in meta["choices"])
            hint = ""
            if isinstance(value, str) and len(value) <= 100:
                close = difflib.get_close_matches(value, meta["choices"], n=1)
                hint = f" — did you mean {close[0]!r}?" if close else ""
            raise TaskError(f"{path}: {where} must be one of {accepted}; got {quoted(value)}{hint}")
        return value
    if kind == "flag":
        if not isinstance(value, bool):
            raise TaskError(f"{path}: {where} must be true or false; got {value!r}")
        return value
    if kind == "text":
        if not isinstance(value, str) or not value.strip():
            raise TaskError(f"{path}: {where} must be a non-empty string; got {quoted(value)}")
        return value
    if kind == "vector":
        if not isinstance(value, (list, tuple)) or len(value) != meta["n"]:
            raise TaskError(
                f"{path}: {where} must be a list of {meta['n']} {meta['dimension']} values; "
                f"got {quoted(value)}"
            )
        return tuple(_parse_quantity(v, meta, f"{where}[{i}]", path) for i, v in enumerate(value))
    if kind == "list":
        if not isinstance(value, (list, tuple)):
            raise TaskError(
                f"{path}: {where} must be a list of mappings ({_fields_of(meta['cls'])}); "
                f"got {quoted(value)}"
            )
        return tuple(
            _parse_section(meta["cls"], item, f"{where}[{i}]", path) for i, item in enumerate(value)
        )
    if kind == "paths":
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise TaskError(f"{path}: {where} must be a list of mesh paths; got {quoted(value)}")
        return tuple(value)
    raise AssertionError(f"unknown field kind {kind}")


def _fields_of(cls) -> str:
    return ", ".join(f.name for f in dataclasses.fields(cls))


def _parse_quantity(value, meta: dict, where: str, path: Path) -> float | None:
    dimension = meta["dimension"]
    if meta.get("allows_auto") and value == "auto":
        return None
    try:
        number = to_si(value, dimension)
    except UnitError as error:
        alternative = " (or 'auto')" if meta.get("allows_auto") else ""
        raise TaskError(f"{path}: {where}: {error}{alternative}") from None
    _check_range(number, meta, where, path, lambda v: format_si(v, dimension))
    return number


def _check_range(number, meta: dict, where: str, path: Path, show) -> None:
    lower, upper = meta.get("lower"), meta.get("upper")
    is_open = meta.get("lower_open", False)
    too_low = lower is not None and (number <= lower if is_open else number < lower)
    too_high = upper is not None and number > upper
    if too_low or too_high:
        low = "-inf" if lower is None else show(lower)
        high = "inf" if upper is None else show(upper)
        bracket = "(" if is_open else "["
        raise TaskError(
            f"{path}: {where} must be in the range {bracket}{low}, {high}]; got {show(number)}"
        )


def _parse_design(raw_finger: dict, family: str, path: Path) -> tuple[Design, tuple[Bound, ...]]:
    """Read the design variables of ``finger``: a fixed value, or ``{min, max[, start]}``."""
    family_variables = FAMILY_VARIABLES[family]
    values, free = {}, []
    for name, variable in DESIGN_VARIABLES.items():
        if name not in raw_finger:
            continue
        where = f"finger.{name}"
        if name not in family_variables:
            raise TaskError(
                f"{path}: {where} is not a variable of the {quoted(family)} finger family "
                f"(its variables: {', '.join(family_variables)})"
            )
        raw = raw_finger[name]
        meta = dict(dimension=variable.dimension, lower=variable.lower, upper=variable.upper)
        if isinstance(raw, dict):
            _check_keys(raw, ["min", "max", "start"], f"{where}.", path)
            for key in ("min", "max"):
                if key not in raw:
                    raise TaskError(
                        f"{path}: {where} needs both 'min' and 'max'; '{key}' is missing"
                    )
            lower = _parse_quantity(raw["min"], meta, f"{where}.min", path)
            upper = _parse_quantity(raw["max"], meta, f"{where}.max", path)
            if lower > upper:
                low, high = (format_si(v, variable.dimension) for v in (lower, upper))
                raise TaskError(f"{path}: {where}: min ({low}) is greater than max ({high})")
            if "start" in raw:
                start = _parse_quantity(raw["start"], meta, f"{where}.start", path)
                if not lower <= start <= upper:
                    raise TaskError(f"{path}: {where}.start must lie between min and max")
            else:
                start = 0.5 * (lower + upper)
            values[name] = start
            if upper > lower:
                free.append(Bound(name, lower, upper))
        else:
            values[name] = _parse_quantity(raw, meta, where, path)
    free.sort(key=lambda b: family_variables.index(b.name))
    return Design(family=family, **values), tuple(free)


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
                f"{_did_you_mean(str(name), list(family_variables))}"
            )
        variable = DESIGN_VARIABLES[name]
        meta = dict(dimension=variable.dimension, lower=variable.lower, upper=variable.upper)
        values[name] = _parse_quantity(raw, meta, f"{where} {name}", task.source)
    design = task.design.with_values(values)
    if design.family == "cutout" and design.d >= task.gripper.finger_thickness:
        raise TaskError(f"{where}: d must be smaller than the finger thickness")
    return design


def declared_field(section: type, name: str) -> dataclasses.Field:
    """The declaration of a task field, e.g. ``declared_field(Evaluation, "seed")``."""
    return {f.name: f for f in dataclasses.fields(section)}[name]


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
        return _parse_value(declaration.metadata, value, flag, _COMMAND_LINE)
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


def _load_part_mesh(mesh_path: Path, units: str, where: str, path: Path) -> MeshData:
    # Imported here so that `load_task` of a bad YAML file stays fast and trimesh is
    # only needed once a mesh is named.
    from gripopt.geometry.mesh import check_volume, load_mesh, repair_solid, urdf_geometry

    problem = input_file_problem(mesh_path, MAX_MESH_BYTES)
    if problem:
        raise TaskError(f"{path}: {where}: mesh file {str(mesh_path)!r} {problem}")
    scale = 1e-3 if units == "mm" else 1.0
    if mesh_path.suffix.lower() == ".urdf":
        # A URDF is in metres; its mesh's scale says how its mesh file is. The same
        # reading as `gripopt plan`'s: the first collision geometry, in the link frame.
        if units != "m":
            raise TaskError(
                f"{path}: {where}: {str(mesh_path)!r} is a URDF, which is in metres (its "
                f"<mesh scale> says how the mesh file is); set object.units: m"
            )
        try:
            mesh, _ = urdf_geometry(mesh_path)
        except ValueError as error:
            raise TaskError(f"{path}: {where}: {error}") from None
    else:
        try:
            mesh = load_mesh(mesh_path, scale, extent_range=None)  # checked below, naming the unit
        except Exception as error:  # any reader failure is a user error here
            raise TaskError(
                f"{path}: {where}: cannot read mesh {str(mesh_path)!r} ({error})"
            ) from None
    problems = check_volume(mesh)
    repair = ""
    if problems:
        # Real CAD exports and scans are often open: the repair `gripopt plan` does,
        # said as a note (Task.notes) with the change of volume it made.
        try:
            repaired = repair_solid(mesh, str(mesh_path))
        except ValueError as error:
            raise TaskError(f"{path}: {where}: {error}") from None
        mesh = repaired.mesh
        repair = (f"{where}: mesh {str(mesh_path)!r} was not a closed volume ("
                  f"{'; '.join(problems)}); repaired: {repaired.describe()}")
    extent = float(np.max(mesh.extents))
    if not 1e-3 <= extent <= 1.0:
        from gripopt.geometry.mesh import unit_mixup_hint

        raise TaskError(
            f"{path}: {where}: mesh {str(mesh_path)!r} is {format_si(extent, 'length')} across "
            f"with object.units = {units!r}, outside 1 mm – 1 m; "
            + unit_mixup_hint(extent, scale).replace("(units:", "(object.units:")
        )
    return MeshData(
        path=mesh_path, vertices=np.asarray(mesh.vertices, float), faces=np.asarray(mesh.faces),
        repair=repair,
    )


def _check_primitive(part: MeshData, primitive: str, path: Path) -> None:
    """The fitted primitive must describe the mesh (volume within 3 %)."""
    from gripopt.geometry.part import primitive_fit

    fit = primitive_fit(part.vertices, part.faces, primitive)
    if abs(fit.volume - fit.mesh_volume) > 0.03 * fit.mesh_volume:
        raise TaskError(
            f"{path}: object.primitive = {primitive!r} does not fit the mesh: the fitted "
            f"{primitive} has {format_si(fit.volume, 'volume')}, the mesh "
            f"{format_si(fit.mesh_volume, 'volume')}; use 'none' to simulate the mesh itself"
        )


def to_yaml(document: dict) -> str:
    """Dump a task document (e.g. ``task.resolved.yaml``) with stable key order."""
    return yaml.safe_dump(document, sort_keys=False, allow_unicode=True)
