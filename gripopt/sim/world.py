"""The pybullet world of one grasp trial: client, engine and contact settings, readings,
named results.

Everything pybullet-specific lives here, in :mod:`gripopt.sim.bodies` (the gripper, the
object and the support, built into the world) and in :mod:`gripopt.sim.trial`; pybullet's
raw tuples are wrapped once into named types (:class:`Contact`, :class:`JointState`).

Frames (docs/concepts.md): world z is up, gravity along -z. The TCP frame is the world frame
rotated 180 deg about x (x_tcp = x_world, y_tcp = -y_world, z_tcp = -z_world): the
gripper approaches from above. At the start of a trial the TCP frame is at the world
origin.
"""

from __future__ import annotations

import operator
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import NamedTuple

import numpy as np

from gripopt.sim._quiet_import import pybullet

GRAVITY = 9.81
"""m/s^2, magnitude of gravity along world -z."""

CARRIAGE_FORCE = 1.0e5
"""N, force limit of the carriage drives: large, so they follow their speed profile."""

# Every engine parameter this simulator relies on, set explicitly for every trial:
# pybullet keeps them across resetSimulation, so a reused server would otherwise run
# with whatever the previous trial left behind. Values are pybullet's defaults except
# where the comment says otherwise.
ENGINE_PARAMETERS = {
    "numSubSteps": 0,
    "useSplitImpulse": 1,
    "splitImpulsePenetrationThreshold": -0.04,
    "collisionFilterMode": 1,
    "contactBreakingThreshold": 0.02,
    "enableFileCaching": 0,
    "restitutionVelocityThreshold": 0.2,
    "erp": 0.2,
    "contactERP": 0.2,
    "frictionERP": 0.2,
    "enableConeFriction": 1,
    # Pair order must not depend on memory addresses, or two runs can differ.
    "deterministicOverlappingPairs": 1,
    "allowedCcdPenetration": 0.04,
    "jointFeedbackMode": 0,
    # 0, not pybullet's 1e-7: the solver then always runs all its iterations. The
    # default stops once the largest squared impulse change is below 1e-7 (N s)^2, a few
    # per cent of a 10 N grip's impulse per step, and a box clamped at 17x its friction
    # limit crept 0.13 mm during the lift (static-hold test).
    "solverResidualThreshold": 0.0,
    "contactSlop": 1.0e-5,
    "enableSAT": 0,
    "constraintSolverType": pybullet.CONSTRAINT_SOLVER_LCP_SI,
    "globalCFM": 0.0,
    "minimumSolverIslandSize": 1024,
    "reportSolverAnalytics": 0,
    "warmStartingFactor": 0.85,
    "numNonContactInnerIterations": 1,
}


class Contact(NamedTuple):
    """One contact point of ``getContactPoints`` / ``getClosestPoints`` (world frame, m, N)."""

    body_a: int
    body_b: int
    link_a: int
    link_b: int
    position_on_a: tuple[float, float, float]
    position_on_b: tuple[float, float, float]
    normal_on_b: tuple[float, float, float]
    """Unit normal on B, pointing from B towards A."""
    distance: float
    """m, negative = penetration (between the shapes' surfaces: hulls have no margin,
    ``bodies.HULL_MARGIN``)."""
    normal_force: float
    """N, 0 for points from ``getClosestPoints``."""


class JointState(NamedTuple):
    """State of a one-dof joint: position (m) and velocity (m/s) for a prismatic joint."""

    position: float
    velocity: float


class Pose(NamedTuple):
    """A rigid transform: position (3,) m and quaternion (x, y, z, w)."""

    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]


@contextmanager
def connect() -> Iterator[int]:
    """Open a private headless pybullet server and close it on exit.

    Yields
    ------
    client : int
        The ``physicsClientId`` to pass to every pybullet call.
    """
    client = pybullet.connect(pybullet.DIRECT)
    if client < 0:
        raise RuntimeError("pybullet could not open a DIRECT physics server")
    try:
        yield client
    finally:
        pybullet.disconnect(physicsClientId=client)


_kept = threading.local()


def kept_client() -> int:
    """This thread's own headless pybullet server, opened on its first use and kept open.

    A chunk of trials runs on it (:func:`gripopt.sim.trial.run_trials`): every trial resets
    the world and sets every engine parameter (:func:`configure_engine`), so a trial on a
    kept server is bit-identical to one on a fresh server (tested), and a worker does not
    pay for a new server per chunk: opening and closing one costs nearly a magnet trial
    (``benchmarks/kept_server.py``; docs/decisions.md, "Trials"). One per thread:
    a server runs one world at a time.

    Returns
    -------
    client : int
        The ``physicsClientId`` to pass to every pybullet call.
    """
    client = getattr(_kept, "client", None)
    if client is None or not pybullet.isConnected(physicsClientId=client):
        client = pybullet.connect(pybullet.DIRECT)
        if client < 0:
            raise RuntimeError("pybullet could not open a DIRECT physics server")
        _kept.client = client
    return client


def configure_engine(client: int, timestep: float, solver_iterations: int) -> None:
    """Reset the world and set every engine parameter; gravity starts off.

    Parameters
    ----------
    client : int
        pybullet client id.
    timestep : float, s
        Fixed simulation step.
    solver_iterations : int
        Constraint solver iterations per step.
    """
    pybullet.resetSimulation(physicsClientId=client)
    pybullet.setPhysicsEngineParameter(
        fixedTimeStep=timestep,
        numSolverIterations=solver_iterations,
        physicsClientId=client,
        **ENGINE_PARAMETERS,
    )
    set_gravity(client, False)


def set_timestep(client: int, timestep: float) -> None:
    """Step by ``timestep`` (s) from now on; the world's state is kept."""
    pybullet.setPhysicsEngineParameter(fixedTimeStep=timestep, physicsClientId=client)


def set_gravity(client: int, is_on: bool) -> None:
    """Switch gravity (world -z, :data:`GRAVITY`) on or off."""
    pybullet.setGravity(0.0, 0.0, -GRAVITY if is_on else 0.0, physicsClientId=client)


def set_friction(client: int, body: int, links: Sequence[int], mu: float) -> None:
    """Set the lateral friction coefficient of ``links`` of ``body`` (-1 = base), with
    friction anchors.

    Without anchors Bullet's friction is a velocity constraint only: the velocity the
    solver leaves after its iterations is never corrected, so a clamped part creeps
    (0.6 mm and 4.7 deg during a lift on the static-hold test, 0.1 mm/s through the
    trapezoid's cruise). An anchored contact point keeps the place where it started
    sticking while its friction impulse stays inside the Coulomb cone, and the solver
    pulls it back at ``frictionERP`` per step (``btPersistentManifold::replaceContactPoint``,
    ``btMultiBodyConstraintSolver::setupMultiBodyContactConstraint``); outside the cone the
    point is replaced, so the part slides as before. The flag acts when either body of a
    contact has it: setting it on the fingers and the support covers every contact.
    """
    for link in links:
        pybullet.changeDynamics(
            body, link, lateralFriction=mu, frictionAnchor=1, physicsClientId=client
        )


def set_spinning_friction(client: int, body: int, links: Sequence[int], torque_arm: float) -> None:
    """Give the contacts of ``links`` of ``body`` torsional friction ``torque_arm`` (m).

    Bullet combines the two bodies' values as ``s_a * mu_b + s_b * mu_a``
    (``btManifoldResult::calculateCombinedSpinningFriction``) and limits the torque about
    each contact point's normal to that value times the point's normal force (measured in
    ``tests/sim/test_static_hold.py``). Every body here but the fingers has spinning friction
    0 and the object has lateral friction 1, so a finger-object contact gets exactly
    ``torque_arm`` and the object-support contact none.
    """
    for link in links:
        pybullet.changeDynamics(body, link, spinningFriction=torque_arm, physicsClientId=client)


def set_contact_stiffness(
    client: int, body: int, links: Sequence[int], stiffness: float, damping: float
) -> None:
    """Make the contacts of ``links`` compliant: stiffness N/m, damping N s/m."""
    for link in links:
        pybullet.changeDynamics(
            body, link, contactStiffness=stiffness, contactDamping=damping, physicsClientId=client
        )


def set_solved_contact_distance(
    client: int, body: int, links: Sequence[int], distance: float
) -> None:
    """Give the solver only the contact points of ``links`` of ``body`` closer than
    ``distance`` (m, between the shapes' surfaces).

    pybullet keeps a pair's points in its manifold until they are
    ``contactBreakingThreshold`` (2 cm) apart, and by default every one of them becomes a
    row of the solver, friction rows included. A point ``d`` apart acts only when the
    bodies approach faster than ``d`` per step (``btMultiBodyConstraintSolver::
    setupMultiBodyContactConstraint``); until then its impulse stays zero and it changes
    nothing. Bullet takes the smaller of the two bodies' values
    (``btCollisionDispatcher::getNewManifold``), so setting it on the fingers and the
    support covers every contact of the part. The manifold itself, and so what
    ``getContactPoints`` reports, is unchanged, but a point beyond ``distance`` keeps the
    normal force of the last step it was solved.
    """
    for link in links:
        pybullet.changeDynamics(
            body, link, contactProcessingThreshold=distance, physicsClientId=client
        )


def collision_margin(client: int, body: int, link: int) -> float:
    """Collision margin (m) pybullet actually uses for ``link`` of ``body``."""
    return float(pybullet.getDynamicsInfo(body, link, physicsClientId=client)[11])


def contacts(client: int, body_a: int, body_b: int) -> list[Contact]:
    """Contact points of the last step between two bodies."""
    return [
        _contact(c)
        for c in pybullet.getContactPoints(bodyA=body_a, bodyB=body_b, physicsClientId=client)
    ]


def closest_points(client: int, body_a: int, body_b: int, distance: float) -> list[Contact]:
    """Closest points between two bodies closer than ``distance`` (m), without stepping."""
    return [
        _contact(c)
        for c in pybullet.getClosestPoints(
            bodyA=body_a, bodyB=body_b, distance=distance, physicsClientId=client
        )
    ]


def min_contact_distance(client: int, body_a: int, body_b: int) -> float | None:
    """Smallest contact distance (m, negative = penetration) of the last step, None if none.

    The per-step fast path of :func:`contacts` (no named tuples built).
    """
    # Positional arguments (link -2: all links, pybullet's default) on the per-step paths:
    # parsing keywords costs 0.2-0.8 us a call (benchmarks/step_checks.py).
    points = pybullet.getContactPoints(body_a, body_b, -2, -2, client)
    return min(points, key=_DISTANCE)[8] if points else None


_DISTANCE = operator.itemgetter(8)  # of a raw contact point


def _contact(raw: tuple) -> Contact:
    return Contact(
        body_a=raw[1],
        body_b=raw[2],
        link_a=raw[3],
        link_b=raw[4],
        position_on_a=raw[5],
        position_on_b=raw[6],
        normal_on_b=raw[7],
        distance=raw[8],
        normal_force=raw[9],
    )


def reset_joint(client: int, body: int, joint: int, position: float, velocity: float) -> None:
    """Put ``joint`` of ``body`` at ``position`` moving at ``velocity``, without stepping."""
    pybullet.resetJointState(body, joint, position, velocity, physicsClientId=client)


def joint_state(client: int, body: int, joint: int) -> JointState:
    """Position and velocity of a one-dof joint."""
    position, velocity, _, _ = pybullet.getJointState(body, joint, client)
    return JointState(position, velocity)


def drive(client: int, body: int, joints: Sequence[int], velocity: float, force: float) -> None:
    """Velocity-control ``joints`` to ``velocity`` (m/s) with force limit ``force`` (N)."""
    pybullet.setJointMotorControlArray(
        body,
        list(joints),
        pybullet.VELOCITY_CONTROL,
        targetVelocities=[velocity] * len(joints),
        forces=[force] * len(joints),
        physicsClientId=client,
    )


def base_pose(client: int, body: int) -> Pose:
    """World pose of a body's base frame (= its centre of mass frame here)."""
    position, orientation = pybullet.getBasePositionAndOrientation(body, client)
    return Pose(position, orientation)


def base_velocity(client: int, body: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Linear (m/s) and angular (rad/s) world velocity of a body's base, as plain tuples
    (read at every step)."""
    return pybullet.getBaseVelocity(body, client)


def link_pose(client: int, body: int, link: int) -> Pose:
    """World pose of a link frame, forward kinematics of the current state (not a step old)."""
    state = pybullet.getLinkState(body, link, 0, 1, client)  # no velocity; forward kinematics
    return Pose(state[4], state[5])


def link_velocity(client: int, body: int, link: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Linear (m/s) and angular (rad/s) world velocity of a link frame, as plain tuples."""
    state = pybullet.getLinkState(body, link, 1, 1, client)  # velocity; forward kinematics
    return state[6], state[7]


def compose(a: Pose, b: Pose) -> Pose:
    """The transform ``a * b`` (b expressed in a's frame, result in a's parent frame)."""
    position, orientation = pybullet.multiplyTransforms(
        a.position, a.orientation, b.position, b.orientation
    )
    return Pose(position, orientation)


def relative(frame: Pose, pose: Pose) -> Pose:
    """``pose`` (world) expressed in ``frame`` (world): ``frame^-1 * pose``."""
    position, orientation = pybullet.invertTransform(frame.position, frame.orientation)
    return Pose(
        *pybullet.multiplyTransforms(position, orientation, pose.position, pose.orientation)
    )


def rotation_matrix(orientation: Sequence[float]) -> np.ndarray:
    """(3, 3) rotation matrix of a quaternion (x, y, z, w)."""
    return np.array(pybullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)


def pose_array(pose: Pose) -> np.ndarray:
    """(7,) [x y z qx qy qz qw] of a pose."""
    return np.array([*pose.position, *pose.orientation], dtype=float)


def camera_image(
    client: int,
    width: int,
    height: int,
    eye: Sequence[float],
    target: Sequence[float],
    up: Sequence[float],
    fov: float,
) -> np.ndarray:
    """(height, width, 3) uint8 RGB image from the headless TinyRenderer.

    Parameters
    ----------
    eye, target, up : sequence of float
        Camera position (m), look-at point (m) and up vector, world frame.
    fov : float, deg
        Vertical field of view.
    """
    view = pybullet.computeViewMatrix(eye, target, up, physicsClientId=client)
    projection = pybullet.computeProjectionMatrixFOV(
        fov, width / height, 0.01, 2.0, physicsClientId=client
    )
    _, _, rgba, _, _ = pybullet.getCameraImage(
        width,
        height,
        view,
        projection,
        renderer=pybullet.ER_TINY_RENDERER,
        physicsClientId=client,
    )
    return np.reshape(np.asarray(rgba, dtype=np.uint8), (height, width, 4))[:, :, :3].copy()


def step(client: int) -> None:
    """Advance the simulation by one fixed timestep."""
    pybullet.stepSimulation(client)
