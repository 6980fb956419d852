"""What the measurements run on: the bench's tasks, parts and grids, and the trial specs
and designs they take from them.

``gripopt bench`` (``bench.py``) and the other scripts share these: stage 1's SMS trial
specs of a part-shaped task (:func:`stage_one_specs`), the first slice of a coordinate
search (:func:`first_slice_designs`), a pybullet_data object as a task of its own
(:func:`foreign_part_task`) and the search stage's dense grids (:data:`SEARCH_GRIDS`,
:func:`grid_designs`). Task paths are the repository's (``tasks/...``).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh
from _repository import ROOT, task_file

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.task import Task, load_task

DEFAULT_TASK = "tasks/magnet.yaml"
SMS_TASK = "tasks/trapezoid_eol.yaml"
GEAR_TASK = "tasks/bevel_gear.yaml"
HYBRID_TASK = "tasks/trapezoid_eol_hybrid.yaml"  # the six-variable sms_cutout run

#: Part-shaped scenes timed trial by trial (key: task); the trapezoid is the one the
#: ratio to the magnet trial is taken of.
PART_SHAPED_TASKS = {"trapezoid": SMS_TASK, "bevel_gear": GEAR_TASK}

#: Parts whose grasp planning is timed: (key, label, path relative to the repository or
#: "pybullet_data:" + path, units, support). The fast automated finger design method
#: publishes 22–122 s per part for its whole design process.
PLANNING_PARTS = (
    ("magnet", "magnet (tasks/)", "tasks/meshes/magnet.stl", "mm", False),
    ("trapezoid", "trapezoid (tasks/)", "tasks/meshes/trapezoid.stl", "mm", True),
    ("bevel_gear", "bevel gear (tasks/)", "tasks/meshes/bevel_gear.stl", "mm", True),
    ("mug", "mug (pybullet_data objects/)", "pybullet_data:objects/mug.urdf", None, False),
    ("lego", "lego brick (pybullet_data lego/)", "pybullet_data:lego/lego.urdf", None, False),
)


#: The part from elsewhere whose first evaluation the bench times: a pybullet_data object
#: nobody here made (2,552 faces: 123 overlapping convex blobs).
FOREIGN_PART = "random_urdfs/123"

#: Its task (a template: ``{family}``, and ``{slot}`` the slot's variables of
#: ``sms_cutout``): the part centred, scaled to a 40 mm largest extent and written as an
#: STL in mm, through part-shaped fingers with a planned grasp; 2 perturbed trials.
FOREIGN_PART_TASK = """\
name: foreign_part
object: {{mesh: part.stl, units: mm, mass: 60 g, friction: 0.5}}
gripper: {{stroke: 60 mm, max_force: 20 N, closing_speed: 50 mm/s, finger_length: 100 mm,
          finger_thickness: 20 mm, tcp_offset: 75 mm}}
grasp: auto
uncertainty:
  generator: sobol
  distribution: uniform
  bounds: {{y: 1 mm, Rx: 2 deg, Ry: 2 deg, Rz: 2 deg}}
finger:
  family: {family}
  B: {{min: 10 mm, max: 40 mm}}
  t: {{min: 0.5 mm, max: 10 mm}}
{slot}  material: {{youngs_modulus: 1.7 GPa, stress_limit: 25 MPa}}
sms: {{holding_force: 20 N, allowable_pressure: 0.1 MPa, insert_youngs_modulus: 5 MPa,
      insert_thickness: 4 mm, stiffness_ratio: 2, safety_offset: 2 mm,
      alignment_tolerance: 2 mm, print_resolution: 0.4 mm, grid_points: 12}}
objective:
  weights: {{S: 0.1, C: 0, A: 1, W: 0.1, R: 0, T: 0.01, V: 0.01, K: 0.1}}
  volume_limit: 200 cm^3
evaluation: {{n_trials: 2, seed: 1, timestep: 1 ms, solver_iterations: 50,
             lift_distance: 50 mm, motion_distance: 0 mm, hold_time: 0.2 s}}
"""


#: The slot's variables of ``sms_cutout`` in :data:`FOREIGN_PART_TASK`.
FOREIGN_PART_SLOT = """\
  d: {min: 0 mm, max: 4 mm, start: 1 mm}
  w: {min: 0 mm, max: 4 mm, start: 0 mm}
  alpha1: {min: 0 deg, max: 180 deg, start: 90 deg}
  alpha2: {min: 0 deg, max: 180 deg, start: 90 deg}
"""


#: The dense grid of a cutout task's search: per free variable (lower, upper, points) in
#: SI units, 4 x 5 x 4 x 4 = 320 designs over the region the good designs of the magnet
#: lie in (the full box's edges score 0: caging, no slot).
CUTOUT_GRID = {
    "d": (2.5e-3, 10e-3, 4),
    "w": (0.0, 5e-3, 5),
    "alpha1": (np.radians(30), np.radians(120), 4),
    "alpha2": (np.radians(30), np.radians(120), 4),
}

#: The search stage's cutout tasks, each with its dense reference grid.
SEARCH_GRIDS = {
    "magnet": ("tasks/magnet.yaml", CUTOUT_GRID),
    "pin": ("tasks/pin.yaml", CUTOUT_GRID),
}


def resolve_task_path(task_path: str | Path) -> Path:
    """The task as given, or the repository's (``tasks/...``) when only that exists."""
    found = task_file(str(task_path))
    return found if found.exists() else Path(task_path)


def grid_designs(grid: dict[str, tuple]) -> list[dict[str, float]]:
    """Every design of a dense grid (``{variable: (lower, upper, points)}``, SI units), the
    first variable slowest and the last fastest."""
    axes = [np.linspace(low, high, n) for low, high, n in grid.values()]
    return [dict(zip(grid, map(float, values))) for values in itertools.product(*axes)]


def first_slice_designs(task: Task) -> list:
    """One slice of the coordinate search: the first free variable over its grid."""
    if not task.free:
        return [task.design]
    bound = task.free[0]
    grid = np.linspace(bound.lower, bound.upper, task.optimizer.n_points)
    return [task.design.with_values({bound.name: float(value)}) for value in grid]


def stage_one_specs(task_path: str | Path, n_trials: int, overrides: Sequence[str] = ()) -> list:
    """Trial specs of stage 1's SMS design (B*, t*) of a task: ``n_trials`` spread evenly
    over its trial set (every variant), as the part-shaped stage times them.

    Parameters
    ----------
    task_path : str or Path
        The task's YAML file; a relative path is the repository's (``tasks/...``).
    n_trials : int
        How many specs; all of them when the set has fewer.
    overrides : sequence of str
        Task field overrides, e.g. ``["finger.family=nominal_cut"]``.

    Returns
    -------
    list of TrialSpec
        In the trial set's order (the measurement scripts of ``benchmarks/`` use them).
    """
    task = load_task(ROOT / task_path, list(overrides))
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        selection = evaluator.fingers.stage.selection
        specs = evaluator.specs(task.design.with_values({"B": selection.B, "t": selection.t}))
    picks = np.unique(np.linspace(0, len(specs) - 1, min(n_trials, len(specs))).round())
    return [specs[int(i)] for i in picks]


def foreign_part_task(name: str, directory: Path, family: str = "sms_cutout") -> Path:
    """Write ``pybullet_data``'s object ``name`` ("random_urdfs/123", the folder of an
    object and its OBJ, or an OBJ file such as "objects/mug.obj") as ``part.stl``
    (centred, largest extent 40 mm, in mm) and :data:`FOREIGN_PART_TASK` for ``family``
    ("sms" or "sms_cutout") beside it into ``directory``; return the task's path."""
    from gripopt.sim import pybullet_data_path

    data = Path(pybullet_data_path())
    path = data / name if name.endswith(".obj") else data / name / f"{Path(name).name}.obj"
    mesh = trimesh.load(path, force="mesh")
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    mesh.apply_scale(40.0 / mesh.extents.max())
    mesh.export(directory / "part.stl")
    task_path = directory / f"foreign_part_{family}.yaml"
    slot = FOREIGN_PART_SLOT if family == "sms_cutout" else ""
    task_path.write_text(FOREIGN_PART_TASK.format(family=family, slot=slot))
    return task_path
