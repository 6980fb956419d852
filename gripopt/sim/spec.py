"""A grasp trial's spec and result: what every engine takes and gives back.

An engine (:mod:`gripopt.sim.trial` for pybullet, :mod:`gripopt.sim.mujoco_trial` for
MuJoCo) takes a :class:`TrialSpec` -- picklable arrays and numbers, SI units, the
object's :class:`Shape` among them -- and returns a :class:`TrialResult`; the protocol
that turns one into the other is :mod:`gripopt.sim.protocol`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STATUSES = ("held", "failure", "interference", "invalid")
"""A trial's outcomes (:attr:`TrialResult.status`)."""


@dataclass(frozen=True)
class Shape:
    """Collision shape of a rigid body in its body frame (m).

    Attributes
    ----------
    kind : str
        "box" | "cylinder" | "sphere" | "hulls".
    dimensions : tuple of float, m
        box: full extents (x, y, z); cylinder: (radius, height), axis = body z;
        sphere: (radius,).
    hulls : tuple of (n, 3) float, m
        kind "hulls": convex pieces in the body frame.
    """

    kind: str
    dimensions: tuple[float, ...] = ()
    hulls: tuple[np.ndarray, ...] = ()


@dataclass(frozen=True)
class TrialSpec:
    """Everything one grasp trial needs, as picklable arrays and numbers (SI units).

    Attributes
    ----------
    finger_hulls : tuple of (n, 3) float, m
        The LEFT finger's convex pieces in the left-finger frame: contact (inner) face is
        the plane x = 0, material at x <= 0, width along y (centred), z = approach
        direction (base at negative z, tip at positive z), TCP at the origin. The right
        finger is the left one rotated 180 deg about z.
    object_shape : Shape
        In the object's body frame = its centre of mass and principal inertia axes.
    object_mass : float, kg
    object_inertia : (3,) float, kg m^2
        Principal moments of inertia.
    object_pose : (7,) float
        [x y z qx qy qz qw] (m, unit quaternion) of the object body frame in the TCP
        frame, perturbation already applied.
    friction : float
        Coulomb coefficient finger-object.
    support_friction : float
        Coulomb coefficient object-support.
    grip_force : float, N
        Force limit of the finger drive; each finger pushes with it.
    closing_speed : float, m/s
        Speed of each finger while closing.
    opening : float, m
        Start distance of each inner face from x = 0 (half the stroke).
    support_z : float or None, m
        TCP-frame z of a support plane behind the object (normal along -z_TCP);
        None = no support.
    lift_distance : float, m
    lift_speed : float, m/s
    acceleration : float, m/s^2
        Ramp of every start/stop of the gripper base (lift, start of the motion).
    motion_distance : float, m
        Length of the linear move along +y_TCP and back; 0 = no motion sequence.
    motion_speed : float, m/s
        SMS paper: 7000 mm/min.
    motion_acceleration : float, m/s^2
        The hard braking and return accelerations that load the grasp.
    hold_time : float, s
    settle_time : float, s
        After the close, before measurement 1, fingers squeezing.
    timestep : float, s
    solver_iterations : int
    drop_distance : float, m
        Slip relative to the TCP beyond which the part is lost.
    max_penetration : float, m
        Deeper finger-object penetration makes the trial invalid.
    max_speed : float, m/s
        A faster part makes the trial invalid.
    insert_stiffness : float or None, N/m
        Contact stiffness of a compliant finger insert; None = rigid fingers.
    insert_damping : float or None, N s/m
        Contact damping of the insert; None = critical for the object mass.
    right_finger_hulls : tuple of (n, 3) float or None, m
        The RIGHT finger's pieces in the left-finger convention (rotated 180 deg about z
        onto the left finger); None = the left finger's pieces (a symmetric pair).
    spinning_friction : float, m
        Torsional friction of every finger-part contact: the largest torque about the
        contact normal per newton of normal force (a contact patch's, see
        :mod:`gripopt.evaluation.contact`); 0 = point contacts that resist no spin.
    skip_cruise : bool
        Cut a constant-speed cruise of the lift or the motion sequence short once the
        part has settled relative to the fingers (the frame is inertial during the
        cruise); acceleration and braking are always simulated. Both engines honour it
        (the protocol is theirs in common).
    rest_time : float, s
        The protocol's rest window: a cruise is sampled every ``rest_time`` before it is
        cut short, and the hold ends once the part has rested relative to the fingers
        this long (:data:`gripopt.sim.protocol.REST_TIME` by default).
    carry_timestep : float or None, s
        The step of the carry (lift, motion sequence, hold), once the grasp has settled
        after the close; None = ``timestep`` throughout.
    approach_gap : float or None, m
        Where the simulated close starts: once the part rests (a part on a support first
        settles on it), the fingers' positions are moved at once, by whole steps of the
        closing speed, to this distance from the part (true geometry); None = the whole
        free approach from the open fingers is simulated.
    """

    finger_hulls: tuple[np.ndarray, ...]
    object_shape: Shape
    object_mass: float
    object_inertia: np.ndarray
    object_pose: np.ndarray
    friction: float
    support_friction: float
    grip_force: float
    closing_speed: float
    opening: float
    support_z: float | None
    lift_distance: float = 0.05
    lift_speed: float = 0.1
    acceleration: float = 2.0
    motion_distance: float = 0.0
    motion_speed: float = 7.0 / 60
    motion_acceleration: float = 10.0
    hold_time: float = 0.2
    settle_time: float = 0.05
    timestep: float = 1e-3
    solver_iterations: int = 50
    drop_distance: float = 0.01
    max_penetration: float = 0.002
    max_speed: float = 5.0
    insert_stiffness: float | None = None
    insert_damping: float | None = None
    right_finger_hulls: tuple[np.ndarray, ...] | None = None
    spinning_friction: float = 0.0
    skip_cruise: bool = True
    rest_time: float = 0.05
    carry_timestep: float | None = None
    approach_gap: float | None = 1.0e-3


@dataclass(frozen=True)
class TrialResult:
    """Outcome of one grasp trial.

    Attributes
    ----------
    status : str
        "held" | "failure" | "interference" | "invalid" (success vs misaligned is
        decided later against a reference trial).
    pose_after_close : (7,) float
        Object pose [x y z qx qy qz qw] in the TCP frame at measurement 1 (NaN if not
        reached).
    pose_after_motion : (7,) float
        The same at measurement 2 (after lift, motion, hold; NaN if not reached).
    contact_points : (k, 3) float, m
        Final finger-object contacts, object body frame.
    contact_normals : (k, 3) float
        Unit normals pointing into the object, object body frame.
    contact_forces : (k,) float, N
        Normal forces.
    contact_finger : (k,) int
        0 = left finger, 1 = right finger.
    max_penetration : float, m
        Deepest finger-object penetration over the trial.
    finger_opening : float, m
        Final distance of the left inner face from x = 0.
    sim_time : float, s
    n_steps : int
    timestep : float, s
        The step actually used (half the spec's after an invalid first attempt).
    wall_time : float, s
        The only field allowed to differ between identical runs.
    """

    status: str
    pose_after_close: np.ndarray
    pose_after_motion: np.ndarray
    contact_points: np.ndarray
    contact_normals: np.ndarray
    contact_forces: np.ndarray
    contact_finger: np.ndarray
    max_penetration: float
    finger_opening: float
    sim_time: float
    n_steps: int
    timestep: float
    wall_time: float
