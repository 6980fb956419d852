"""FGAFD-style grasp planning: candidate parallel-jaw grasps of a part, ranked.

FGAFD paper, §III.A. The part's surface is analysed once (a PCA frame and bounding
volume, and a kd-tree of surface points paired with their facet normals); candidate
grasps are then sampled on a grid over the bounding volume for a set of approach and
closing directions, each closed *kinematically* (two flat finger boxes move along the
closing axis to first contact — no dynamics, no simulator), scored by how parallel the
facet normals at the contacts are to the closing direction (eq. 1–2), averaged over
Gaussian pose perturbations, ranked by quality over distance to the centre of mass and
thinned to a diverse top-k.

Frames (docs/concepts.md). A grasp is the part's pose in the TCP frame: x = closing direction
(the left finger sits at -x and closes toward +x), y = finger width (B), z = approach
(out of the gripper along the finger; the finger base is at z = -tcp_offset, its tip at
z = L - tcp_offset). With a support the part lies on a table as it is modelled: its mesh
frame's +z is up and the table touches its lowest point, so the gripper approaches from
above (z_TCP = -z_mesh) and the table is at the part's far side along +z_TCP (where the
simulator puts it, ``gripopt.evaluation.evaluator``).

Decisions where the paper is silent (also in ``docs/decisions.md`` by the lead):

- **Grid.** Candidates are not sampled along the closing axis: a parallel gripper's
  coupled fingers centre themselves, so the TCP is put midway between the two contacts.
  Along y (width) the finger centre visits every cell of the bounding volume; along z the
  grid covers both the finger *tip* inside the volume (the paper keeps "the tip of the
  manipulator within the bounding volume") and the TCP inside the volume (a deep grasp
  with the finger reaching past the part). The cell size is ``step`` (the robot's
  repeatability), raised to ``size / MAX_CELLS`` so a large part still plans in seconds.
- **Directions.** Without a support: approach along ±each principal axis, closing along
  the other two principal axes and ``N_ROLLS - 2`` directions between them (every
  180°/N_ROLLS about the approach). With a support: approach from above only, closing
  along the horizontal principal axes of the part and the same rolls between them.
- **Kinematic close.** Surface points (mesh vertices and area-weighted samples) are
  binned into (y, z) cells per direction pair; a finger's footprint (|y| <= B/2, z from
  base to tip) covers whole cells. The first contact is the extreme point along x in the
  footprint; the **contact patch** is every footprint point within CONTACT_TOLERANCE of
  it (the finger's flat face touches all of them), and the contact point is the patch's
  centroid — on a flat face this is the middle of the touched area, so the two contacts
  of a box are antipodal whatever the tessellation. The finger's back is unbounded
  (conservative): any footprint point outside the open fingers is a collision.
- **Rejections.** No point in a footprint (no contact); the part wider than the stroke
  less 2·CLEARANCE; any part point behind the finger base within the finger width band
  (the gripper body is there, and the fingers came in along z); with a support, a
  fingertip closer than CLEARANCE to the table.
- **Normals.** The paper's kd-tree stores facet centres with their normals; a centre is a
  poor stand-in for a large facet (a box has 12), so the tree also holds the
  area-weighted surface samples, each with the normal of the facet it was drawn on. The
  contact normal is the normal stored at the point nearest the patch centroid.
- **Quality** (eq. 1–2, whose printed form is lost in the postprint):
  q = |n_l·x| · |n_r·x| · |cos∠(p_r - p_l, x)|, the product of the two contact
  cosines and the antipodality of the contact line; q = 0 for a failed close.
- **Friction** (force closure of two contacts): the flat fingers push along the
  closing direction, and a face takes that push only within its friction cone, atan μ
  about its normal (μ the task's ``object.friction``, 0.5 without a task). A candidate
  whose closing direction leaves the cone at either contact is squeezed out of the
  grasp — a cone's flanks steeper than atan μ, as the bevel gear's 30.2° against
  26.6° — and is rejected; a perturbed pose outside the cone scores q = 0. Each grasp
  records its two cone angles, the margin atan μ − the larger, and the wedge angle
  between the two faces.
- **Robustness**: the mean of q over ``n_perturbations`` Gaussian perturbations
  δ = (x, y, z, Rx, Ry, Rz) ~ N(0, σ) applied in the part frame, as the simulator applies
  them (docs/concepts.md); q of the nominal pose when ``n_perturbations == 0``. It is computed
  exactly (on the points, not cells) for the best N_ROBUST_PER_K · top_k diverse
  candidates by nominal score only — the others cannot make the top k.
- **Rank**: score = robust_quality / ((1 + d / D) · (1 + width / stroke) · (1 + r / L)),
  r = how far the contacts are from the TCP along the approach, L = the finger length
  (a grasp at the fingertips ranks below the same grasp at the TCP, where the grip
  force is specified and a cutout sits), d = distance
  from the grasp centre (midpoint of the contacts) to the centre of mass (of the solid;
  the surface centroid if it is not one), D = the largest side of the PCA bounding box,
  width = the finger opening at contact. The paper divides by d, which is unbounded at
  d = 0; 1 + d/D keeps the score in [0, 1] and unitless. The paper has no width term;
  without one a box's grasps across its long and short sides tie (both faces are
  parallel), while the narrow grasp leaves more of the stroke as clearance for the
  vision system's pose error and travels less — so each relative lever (off-centre
  distance, opening used) divides the quality alike.
- **Diversity**: greedy in score order; a grasp is skipped when an already kept one has
  its centre closer than ``min_distance`` *and* its orientation closer than
  ``min_angle``.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from gripopt.common.perturb import make_rng
from gripopt.common.poses import matrix_from_delta
from gripopt.planning.close import Jaws, close_exactly, nominal_quality, screen_cells
from gripopt.planning.surface import grasp_directions, part_surface, principal_frame
from gripopt.task import Task

__all__ = [
    "Grasp",
    "GraspList",
    "plan_for_task",
    "plan_grasps",
    "with_planned_grasp",
]

#: Largest number of grid cells along any axis of a direction pair's bounding box; the
#: cell size grows to ``size / MAX_CELLS`` beyond it (at most ~64 × 96 candidates per
#: direction pair, 42 pairs: planning takes no longer for a larger part).
MAX_CELLS = 64

#: Candidates whose robustness is computed exactly, per grasp kept.
N_ROBUST_PER_K = 20

MM = 1e-3
DEG = math.pi / 180.0

#: μ between part and fingers when nothing says otherwise (a mesh or URDF planned without
#: a task): gripopt's default ``object.friction``.
DEFAULT_FRICTION = 0.5


@dataclass(frozen=True, eq=False)
class Grasp:
    """One ranked parallel-jaw grasp: the part's pose in the TCP frame and its scores.

    Attributes
    ----------
    position : (3,) float, m
        Part origin in the TCP frame.
    rotation : (3,) float, rad
        Part orientation in the TCP frame, XYZ fixed-axis angles (``gripopt.common.poses``).
    quality : float
        Grasp quality of the nominal pose, in [0, 1] (module docstring).
    robust_quality : float
        Mean quality over the perturbed poses, in [0, 1].
    score : float
        Ranking score, robust_quality / ((1 + d / D)(1 + width / stroke)(1 + r / L)), in
        [0, 1].
    contacts : (2, 3) float, m
        Left and right contact points (patch centroids) in the part's mesh frame.
    width : float, m
        Finger opening at contact (distance between the two finger faces).
    is_supported : bool
        Planned with the part on a table (``support: table`` in a task file).
    cone_angles : (2,) float, rad
        At the left and right contact, the angle between the closing direction and the
        face's normal; the grasp holds by friction alone only where both are within
        atan μ.
    friction_margin : float, rad
        atan μ minus the larger cone angle (> 0: inside both friction cones).
    wedge_angle : float, rad
        The angle between the two faces under the fingers (0: parallel faces; a wedge
        whose faces each lean θ from the closing direction has 2θ).
    """

    position: np.ndarray
    rotation: np.ndarray
    quality: float
    robust_quality: float
    score: float
    contacts: np.ndarray
    width: float
    is_supported: bool = False
    cone_angles: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    friction_margin: float = math.nan
    wedge_angle: float = 0.0

    @property
    def tcp_from_part(self) -> np.ndarray:
        """(4, 4) pose of the part in the TCP frame."""
        matrix = np.eye(4)
        matrix[:3, :3] = Rotation.from_euler("xyz", self.rotation).as_matrix()
        matrix[:3, 3] = self.position
        return matrix

    @property
    def centre(self) -> np.ndarray:
        """(3,) m, midpoint of the two contacts in the part's mesh frame."""
        return self.contacts.mean(axis=0)

    def to_fragment(self) -> dict:
        """The task file's ``grasp:`` section for this grasp, with units.

        Returns
        -------
        fragment : dict
            ``{"position": ["12.5 mm", ...], "rotation": ["90 deg", ...], "support":
            "table"|"none"}``, ready for ``yaml.safe_dump`` under ``grasp:``.
        """
        # Rounded to 1 µm and 0.001° — far below any robot's repeatability — so the
        # YAML reads cleanly; -0 is written as 0.
        position = [f"{round(float(v) / MM, 3) + 0.0:g} mm" for v in self.position]
        rotation = [f"{round(float(v) / DEG, 3) + 0.0:g} deg" for v in self.rotation]
        return {
            "position": position,
            "rotation": rotation,
            "support": "table" if self.is_supported else "none",
        }


class GraspList(list):
    """The ranked grasps of one :func:`plan_grasps` call, best first, plus its record.

    A plain list of :class:`Grasp` with the facts of the run as attributes.

    Attributes
    ----------
    planning_time : float, s
        Wall time of the call (the paper's design process time, grasp stage).
    step : float, m
        Grid cell size actually used (``step`` raised for large parts).
    n_candidates : int
        Grid positions × direction pairs closed.
    n_feasible : int
        Candidates that passed every rejection test.
    friction : float
        The μ of the friction test.
    n_outside_cone : int
        Candidates that closed but were rejected by the friction test: the contact line
        outside a friction cone (the faces would squeeze the part out).
    """

    def __init__(
        self,
        grasps,
        *,
        planning_time,
        step,
        n_candidates,
        n_feasible,
        friction=DEFAULT_FRICTION,
        n_outside_cone=0,
    ):
        super().__init__(grasps)
        self.planning_time = float(planning_time)
        self.step = float(step)
        self.n_candidates = int(n_candidates)
        self.n_feasible = int(n_feasible)
        self.friction = float(friction)
        self.n_outside_cone = int(n_outside_cone)


# ---------------------------------------------------------------------------------------
# Ranking


def _rotation_angles(rotations: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(k,) rad, angle of the rotation between each of ``rotations`` and ``reference``."""
    traces = np.einsum("kij,ij->k", rotations, reference)
    return np.arccos(np.clip((traces - 1) / 2, -1.0, 1.0))


def _tcp_in_part(grasp: Grasp) -> np.ndarray:
    """(3,) m, the TCP's position in the part's mesh frame."""
    return -grasp.tcp_from_part[:3, :3].T @ grasp.position


def _score(quality, distance, width, size, stroke, reach, finger_length):
    """Ranking score: quality / ((1 + d / D)(1 + width / stroke)(1 + r / L)).

    r is how far out along the fingers the contacts are from the TCP: grasps held at
    the fingertips rank below the same grasp held at the TCP, where the gripper's force
    is specified and where a cutout sits (module docstring).
    """
    return quality / ((1 + distance / size) * (1 + width / stroke) * (1 + reach / finger_length))


def _diverse(order, centres, rotations, n_keep, min_distance, min_angle) -> list[int]:
    """Greedy diverse subset in the given order (indices into the arrays)."""
    kept: list[int] = []
    for index in order:
        if kept:
            close = np.linalg.norm(centres[kept] - centres[index], axis=1) < min_distance
            if close.any():
                subset = np.asarray(kept)[close]
                if (_rotation_angles(rotations[subset], rotations[index]) < min_angle).any():
                    continue
        kept.append(int(index))
        if len(kept) == n_keep:
            break
    return kept


def _xyz_angles(matrix: np.ndarray) -> np.ndarray:
    """(3,) rad, XYZ fixed-axis angles of a rotation matrix."""
    with warnings.catch_warnings():
        # At Ry = ±90° the angles are not unique; scipy's choice is still exact.
        warnings.filterwarnings("ignore", message="Gimbal lock", category=UserWarning)
        return Rotation.from_matrix(matrix).as_euler("xyz")


def _positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    value = float(value)
    is_ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not is_ok:
        interval = "[0, inf)" if allow_zero else "(0, inf)"
        raise ValueError(
            f"The '{name}' parameter of plan_grasps must be a float in the range {interval}. "
            f"Got {value!r} instead."
        )
    return value


def plan_grasps(
    mesh: trimesh.Trimesh,
    *,
    stroke: float = 0.05,
    finger_width: float = 0.025,
    finger_length: float = 0.1,
    finger_thickness: float = 0.02,
    tcp_offset: float = 0.075,
    support: bool = False,
    step: float = 1e-3,
    sigma_position: float = 1e-4,
    sigma_angle: float = 0.05 * DEG,
    n_perturbations: int = 10,
    top_k: int = 5,
    min_distance: float = 5e-3,
    min_angle: float = 15 * DEG,
    friction: float = DEFAULT_FRICTION,
    rng: np.random.Generator,
) -> GraspList:
    """Plan parallel-jaw grasps of a part with flat fingers (FGAFD paper, §III.A).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Part in metres, in its own (mesh) frame; with ``support`` its +z is up.
    stroke : float, m
        Full opening of the gripper (fingers open at x = ±stroke/2).
    finger_width : float, m
        B, along y.
    finger_length : float, m
        L, along z, from the base (z = -tcp_offset) to the tip.
    finger_thickness : float, m
        H along x (kept for the drawing; the close treats the finger back as unbounded).
    tcp_offset : float, m
        Distance from the finger base to the TCP along z.
    support : bool
        The part lies on a table at its lowest point (mesh frame +z up); the gripper
        approaches from above and no fingertip may come within CLEARANCE of the table.
    step : float, m
        Grid spacing, the robot's repeatability; raised to ``size / MAX_CELLS`` for parts
        larger than ``MAX_CELLS · step`` (``GraspList.step`` records the value used).
    sigma_position, sigma_angle : float, m and rad
        σ of the Gaussian pose perturbations (defaults: the paper's 0.1 mm and 0.05°).
    n_perturbations : int
        Perturbed poses per candidate for the robust quality.
    top_k : int
        Number of grasps returned (fewer if fewer are feasible and diverse).
    min_distance : float, m
        Diversity: grasp centres closer than this ...
    min_angle : float, rad
        ... and orientations closer than this count as the same grasp.
    friction : float
        μ between part and fingers. A candidate whose closing direction leaves the friction
        cone (atan μ about the face normal) at either contact cannot hold by friction
        and is rejected (:func:`cone_angles`); ``GraspList.n_outside_cone`` counts them.
    rng : numpy.random.Generator
        From ``gripopt.common.perturb.make_rng`` (surface samples and perturbations).

    Returns
    -------
    grasps : GraspList
        Best first; empty if no candidate is feasible. ``planning_time`` (s) and the grid
        statistics are attributes.
    """
    start = time.perf_counter()
    for name, value in (
        ("stroke", stroke),
        ("finger_width", finger_width),
        ("finger_length", finger_length),
        ("finger_thickness", finger_thickness),
        ("step", step),
        ("min_angle", min_angle),
    ):
        _positive(name, value)
    for name, value in (
        ("tcp_offset", tcp_offset),
        ("sigma_position", sigma_position),
        ("sigma_angle", sigma_angle),
        ("min_distance", min_distance),
        ("friction", friction),
    ):
        _positive(name, value, allow_zero=True)
    if int(top_k) < 1 or int(n_perturbations) < 0:
        raise ValueError(
            "The 'top_k' parameter of plan_grasps must be an int >= 1 and 'n_perturbations' "
            f"an int >= 0. Got {top_k!r} and {n_perturbations!r} instead."
        )
    gripper = Jaws(stroke, finger_width, finger_length, finger_thickness, tcp_offset)
    _, extents = principal_frame(mesh)
    cell = max(float(step), float(extents.max()) / MAX_CELLS)
    surface = part_surface(mesh, cell, rng)

    # Screen every direction pair on cells.
    rotations, tcps, lefts, rights, qualities, widths = [], [], [], [], [], []
    n_candidates = n_outside_cone = 0
    cone = math.atan(friction)
    for rotation in grasp_directions(surface, support):
        tcp, (left, right), n = screen_cells(surface.points, rotation, gripper, support, cell)
        n_candidates += n
        if len(tcp) == 0:
            continue
        # A candidate outside a friction cone cannot hold: rejected with the others.
        quality, angles = nominal_quality(surface, rotation, left, right)
        inside = angles.max(axis=1, initial=0.0) <= cone
        n_outside_cone += int((~inside).sum())
        if not inside.any():
            continue
        tcp, left, right = tcp[inside], left[inside], right[inside]
        rotations.append(np.broadcast_to(rotation, (len(tcp), 3, 3)))
        tcps.append(tcp)
        lefts.append(left @ rotation)  # part frame
        rights.append(right @ rotation)
        qualities.append(quality[inside])
        widths.append(right[:, 0] - left[:, 0])
    if not tcps:
        return GraspList(
            [],
            planning_time=time.perf_counter() - start,
            step=cell,
            n_candidates=n_candidates,
            n_feasible=0,
            friction=friction,
            n_outside_cone=n_outside_cone,
        )
    rotations = np.concatenate(rotations)
    tcps = np.concatenate(tcps)
    centres = 0.5 * (np.concatenate(lefts) + np.concatenate(rights))
    qualities = np.concatenate(qualities)
    distances = np.linalg.norm(centres - surface.centre_of_mass, axis=1)
    widths = np.concatenate(widths)
    tcp_in_part = np.einsum("kji,kj->ki", rotations, tcps)
    reaches = np.abs(np.einsum("ki,ki->k", centres - tcp_in_part, rotations[:, 2, :]))
    scores = _score(qualities, distances, widths, surface.size, stroke, reaches, finger_length)
    # Ties (the same contacts from several TCP depths) go to the TCP nearest the centre.
    tie_break = np.linalg.norm(tcp_in_part - surface.centre_of_mass, axis=1)
    order = np.lexsort((tie_break, -scores))
    shortlist = _diverse(
        order, centres, rotations, N_ROBUST_PER_K * int(top_k), min_distance, min_angle
    )

    # Exact nominal and perturbed closes of the shortlist.
    grasps = []
    for index in shortlist:
        nominal = np.eye(4)
        nominal[:3, :3] = rotations[index]
        nominal[:3, 3] = -tcps[index]
        sigmas = np.array([sigma_position] * 3 + [sigma_angle] * 3)
        deltas = rng.normal(size=(int(n_perturbations), 6)) * sigmas
        poses = np.concatenate(
            [
                nominal[None],
                nominal @ np.array([matrix_from_delta(d) for d in deltas])
                if len(deltas)
                else np.zeros((0, 4, 4)),
            ]
        )
        quality, contacts, width, angles, wedges = close_exactly(
            surface, poses, gripper, support, friction
        )
        if quality[0] <= 0:
            n_outside_cone += bool(angles[0].max() > cone)  # the exact close's own test
            continue
        robust = float(quality[1:].mean()) if len(deltas) else float(quality[0])
        centre = contacts[0].mean(axis=0)
        distance = float(np.linalg.norm(centre - surface.centre_of_mass))
        tcp_in_part = -nominal[:3, :3].T @ nominal[:3, 3]
        reach = abs(float((centre - tcp_in_part) @ nominal[2, :3]))
        grasps.append(
            Grasp(
                position=nominal[:3, 3].copy(),
                rotation=_xyz_angles(nominal[:3, :3]),
                quality=float(quality[0]),
                robust_quality=robust,
                score=float(
                    _score(robust, distance, width[0], surface.size, stroke, reach, finger_length)
                ),
                contacts=contacts[0],
                width=float(width[0]),
                is_supported=bool(support),
                cone_angles=angles[0].copy(),
                friction_margin=float(cone - angles[0].max()),
                wedge_angle=float(wedges[0]),
            )
        )
    # Scores within 1e-3 tie (sampling noise of the patch centroids); ties go to the TCP
    # nearest the centre of mass, then to the nominal order (a stable sort).
    grasps.sort(
        key=lambda g: (
            -round(g.score, 3),
            float(np.linalg.norm(_tcp_in_part(g) - surface.centre_of_mass)),
        )
    )
    if grasps:
        kept = _diverse(
            range(len(grasps)),
            np.array([g.centre for g in grasps]),
            np.array([g.tcp_from_part[:3, :3] for g in grasps]),
            int(top_k),
            min_distance,
            min_angle,
        )
        grasps = [grasps[k] for k in kept]
    return GraspList(
        grasps,
        planning_time=time.perf_counter() - start,
        step=cell,
        n_candidates=n_candidates,
        n_feasible=len(tcps),
        friction=friction,
        n_outside_cone=n_outside_cone,
    )


def part_mesh(task: Task) -> trimesh.Trimesh:
    """The task's nominal part in its own (mesh) frame, m — what the planner plans on."""
    return trimesh.Trimesh(task.part.vertices, task.part.faces, process=False)


def plan_for_task(task: Task, top_k: int = 5) -> GraspList:
    """Plan grasps of a task's nominal part with the task's gripper and fingers.

    The perturbations of the robust quality are the task's pose uncertainty (σ per
    axis: the Gaussian σ, or a/√3 of a uniform ±a — the largest linear and angular ones).
    """
    mesh = part_mesh(task)
    bounds = task.uncertainty.bounds.as_array()
    spread = bounds if task.uncertainty.distribution == "gaussian" else bounds / np.sqrt(3)
    return plan_grasps(
        mesh,
        stroke=task.gripper.stroke,
        finger_width=task.design.B,
        finger_length=task.gripper.finger_length,
        finger_thickness=task.gripper.finger_thickness,
        tcp_offset=task.gripper.tcp_offset,
        support=task.grasp.support == "table",
        step=task.grasp.planning_step,
        sigma_position=float(max(spread[:3].max(), 1e-5)),
        sigma_angle=float(max(spread[3:].max(), 1e-5)),
        top_k=top_k,
        friction=task.object.friction,
        # Its own seed: changing the trial set (evaluation.seed) must not move the grasp.
        rng=make_rng(task.grasp.planning_seed),
    )


#: A planned grasp scoring below this is worth a second look before simulating: the
#: bundled parts' best grasps score 0.48 (trapezoid) to 0.61 (magnet); the score is the
#: robust contact quality divided by the distance, width and reach terms.
LOW_SCORE = 0.25


def with_planned_grasp(task: Task) -> tuple[Task, Grasp | None]:
    """The task with ``grasp: auto`` replaced by its best planned grasp.

    Returns the task unchanged (and None) when its grasp is given. The planned grasp is
    also written into the task document, so ``task.resolved.yaml`` records it.

    Raises
    ------
    ValueError
        When no grasp is feasible for the task's gripper (stroke, support, fingers).
    """
    if task.grasp.mode != "auto":
        return task, None
    grasps = plan_for_task(task, top_k=1)
    if not grasps:
        raise ValueError(
            f"{task.source}: grasp: auto found no feasible grasp of {task.part.path.name} "
            f"for a {task.gripper.stroke * 1e3:g} mm stroke and {task.design.B * 1e3:g} mm "
            "wide fingers; widen the stroke or give the grasp"
        )
    best = grasps[0]
    grasp = dataclasses.replace(
        task.grasp,
        mode="given",
        position=tuple(float(v) for v in best.position),
        rotation=tuple(float(v) for v in best.rotation),
    )
    raw = copy.deepcopy(task.raw)
    raw["grasp"] = {
        **best.to_fragment(),
        "support": task.grasp.support,
        "planning_seed": task.grasp.planning_seed,
    }
    return dataclasses.replace(task, grasp=grasp, raw=raw), best
