"""One grasp trial in pybullet: ``run_trial(spec) -> TrialResult`` (docs/concepts.md).

A trial is a pure function of its :class:`TrialSpec`: a fresh headless pybullet server is
opened for it, the world is built from the spec's arrays, every engine parameter is set,
and the server is closed again. Same spec, same result, bit for bit, in any process and
in any order (only ``wall_time`` differs).

The protocol itself (phases, ending rules, cruise skipping, classification) is
:class:`gripopt.sim.protocol.ProtocolTrial`; this module supplies pybullet's world and
hooks.

``run_trials(specs)`` runs a chunk on the thread's kept server (``world.kept_client``),
reset and rebuilt per trial: bit-identical to ``run_trial``, without opening and closing
a server per trial or per chunk (which costs more than the rebuild).

Friction: pybullet multiplies the coefficients of the two bodies in contact, so the
object gets 1.0, the fingers ``friction`` and the support ``support_friction``: each
product is then exactly the spec's value (and a friction of 0 stays representable).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from gripopt.sim import bodies, world
from gripopt.sim.protocol import (  # noqa: F401 (re-exported: the trial's public names)
    CLOSE_TIME_FACTOR,
    CONTACT_DISTANCE,
    INTERFERENCE_TOLERANCE,
    REST_ANGULAR_SPEED,
    REST_SPEED,
    REST_TIME,
    STALL_SPEED_FRACTION,
    STALL_TIME,
    InvalidSimulation,
    ProtocolTrial,
    Watch,
    trial_duration,
    with_half_step_retry,
)
from gripopt.sim.spec import STATUSES, Shape, TrialResult, TrialSpec  # noqa: F401 (re-exported)

MANY_PIECES = 16
"""A part of more convex pieces than this has its contacts pruned (``_reachable_pieces``
and the support hull). Below it there is little to save, and on the trapezoid's
variants (2 and 7 pieces) the changed contact distribution on the table moved the
median rotation error after closure by up to 0.4 deg -- the simulator's own
sensitivity, but not a change worth making to the bundled results."""

PIECE_MARGIN = 3.0e-3
"""m, an object piece farther than this from the band the fingers sweep is not simulated
(see ``_reachable_pieces``)."""

SOLVED_APPROACH_SPEED = 0.3
"""m/s: contact points of the fingers and the support farther apart than this speed
times the timestep (0.3 mm at 1 ms) are left out of the solver
(``world.set_solved_contact_distance``); a faster gripper raises it (see
:func:`solved_contact_distance`). Such a point would act only if the bodies approached
faster than this; the fingers close on each other at twice the closing speed (0.1 m/s
on the bundled grippers), and the farthest-apart point measured with a force, over the
bundled scenes, was 0.133 mm apart. In stage 1's SMS fingers a quarter of the
trapezoid's contact points are such stale neighbours of the contact patch, and the
trials stay the same bit for bit (``python benchmarks/solved_contacts.py``,
docs/decisions.md; tested)."""

SOLVED_CLOSING_FACTOR = 3.0
"""The solved approach speed is at least this many times the speed at which the fingers
close on each other (twice the closing speed): 0.3 m/s for the bundled 50 mm/s."""

OnStep = Callable[[int, float, world.Pose], None]
"""Callback ``on_step(client, sim_time, tcp_pose)`` after every step (rendering)."""


def run_trial(spec: TrialSpec, watch: Watch | None = None) -> TrialResult:
    """Simulate one grasp trial (docs/concepts.md) in a private pybullet server.

    Parameters
    ----------
    spec : TrialSpec
    watch : callable or None
        A watcher of each attempt (:data:`gripopt.sim.protocol.Watch`; see :func:`simulate`).

    Returns
    -------
    TrialResult
        An ``"invalid"`` result (never an exception) when the simulation blew up at the
        spec's timestep and again at half of it.
    """
    return with_half_step_retry(
        lambda timestep: simulate(spec, timestep, watch=watch), spec.timestep
    )


def run_trials(specs: Sequence[TrialSpec]) -> list[TrialResult]:
    """Run a chunk of trials on this thread's kept pybullet server (``world.kept_client``),
    rebuilt from scratch for each trial.

    Bit-identical to ``[run_trial(s) for s in specs]`` (tested, also after failed and
    invalid trials and after other chunks: ``resetSimulation`` plus a full rebuild leaves
    no state behind, unlike ``restoreState``) and cheaper: opening and closing a server
    costs more than a world rebuild, and a worker's server outlives its chunks.

    Parameters
    ----------
    specs : sequence of TrialSpec

    Returns
    -------
    list of TrialResult
        In the order of ``specs``.
    """
    results = []
    client = world.kept_client()
    for spec in specs:
        results.append(
            with_half_step_retry(
                lambda timestep, spec=spec: simulate(spec, timestep, client=client), spec.timestep
            )
        )
    return results


def simulate(
    spec: TrialSpec,
    timestep: float,
    on_step: OnStep | None = None,
    is_visual: bool = False,
    client: int | None = None,
    watch: Watch | None = None,
) -> TrialResult:
    """Run the trial protocol once at ``timestep`` (s), without the invalid-retry.

    Parameters
    ----------
    spec : TrialSpec
    timestep : float, s
    on_step : callable or None
        Called as ``on_step(client, sim_time, tcp_pose)`` (s, world pose of the TCP)
        after every step and once before the first; used by :mod:`gripopt.sim.render`.
    is_visual : bool
        Give the bodies visual shapes (rendering).
    client : int or None
        An open pybullet client to reset and reuse; None = a private one for this call.
    watch : callable or None
        ``watch(attempt)`` as each phase starts and after every step
        (:data:`gripopt.sim.protocol.Watch`); the attempt's pybullet handles are
        ``client``, ``object`` (the part's body), ``gripper`` (a :class:`bodies.Gripper`),
        ``support`` (None without one) and ``finger_of_link`` (gripper link -> finger).

    Returns
    -------
    TrialResult
        With ``wall_time`` of this attempt.
    """
    if client is None:
        with world.connect() as own_client:
            return simulate(spec, timestep, on_step, is_visual, own_client, watch)
    start = time.perf_counter()
    return _Trial(client, spec, timestep, on_step, is_visual).run_attempt(watch, start)


class _Trial(ProtocolTrial):
    """The state of one attempt: bodies, clock, measurements."""

    def __init__(
        self, client: int, spec: TrialSpec, timestep: float, on_step: OnStep | None, is_visual: bool
    ) -> None:
        super().__init__(spec, timestep)
        self.client = client
        self.on_step = on_step
        world.configure_engine(client, timestep, spec.solver_iterations)
        self.object_pose: world.Pose | None = None  # of the last step, set by _check
        # The carriages' last target speeds (m/s), set when the close starts them at 0.
        self.carriage_speeds = {"lift": math.nan, "motion": math.nan}
        self.support = None
        if spec.support_z is not None:
            # TCP z maps to world -z at the start pose (TCP at the world origin).
            self.support = bodies.build_support(client, -float(spec.support_z), is_visual)
            world.set_friction(client, self.support, [-1], spec.support_friction)
            world.set_gravity(client, True)
        shape = spec.object_shape
        object_pose = np.asarray(spec.object_pose, dtype=float)
        tcp = world.Pose((0.0, 0.0, 0.0), bodies.TCP_ORIENTATION)
        pose = world.compose(tcp, world.Pose(tuple(object_pose[:3]), tuple(object_pose[3:])))
        # A part of many pieces: the fingers touch only the pieces they can reach, the
        # support only the hull of all of them (exact for a plane: it cannot enter a
        # concavity), one contact pair instead of one per piece resting on it.
        pieces = shape.hulls
        support_hull = None
        if shape.kind == "hulls" and len(shape.hulls) > MANY_PIECES:
            pieces = _reachable_pieces(spec, object_pose)
            if self.support is not None:
                support_hull = np.concatenate([np.asarray(h, dtype=float) for h in shape.hulls])
        has_support_hull = support_hull is not None
        self.support_hull_link = len(pieces) - 1 if has_support_hull else None
        self.object = bodies.build_object(
            client,
            shape.kind,
            shape.dimensions,
            pieces,
            spec.object_mass,
            np.asarray(spec.object_inertia, dtype=float),
            pose,
            is_visual,
            support_hull=support_hull,
        )
        self.gripper = bodies.build_gripper(
            client,
            spec.finger_hulls,
            spec.opening,
            is_visual,
            spec.right_finger_hulls,
        )
        finger_links = [*self.gripper.finger_links[0], *self.gripper.finger_links[1]]
        n_object_links = len(pieces) - 1 + int(has_support_hull)
        if n_object_links > 0:
            bodies.exclude_own_pairs(
                client, self.object, range(-1, n_object_links), bodies.OBJECT_GROUP
            )
        if len(finger_links) > 2:
            bodies.exclude_own_pairs(client, self.gripper.body, finger_links, bodies.GRIPPER_GROUP)
        if has_support_hull:
            bodies.route_support_contacts(
                client,
                self.object,
                self.support_hull_link,
                self.support,
                self.gripper.body,
                finger_links,
            )
        world.set_friction(client, self.gripper.body, finger_links, spec.friction)
        solved_distance = solved_contact_distance(spec, timestep)
        world.set_solved_contact_distance(client, self.gripper.body, finger_links, solved_distance)
        if self.support is not None:
            world.set_solved_contact_distance(client, self.support, [-1], solved_distance)
        world.set_spinning_friction(client, self.gripper.body, finger_links, spec.spinning_friction)
        if spec.insert_stiffness is not None:
            damping = spec.insert_damping
            if damping is None:
                damping = 2.0 * math.sqrt(spec.insert_stiffness * spec.object_mass)
            world.set_contact_stiffness(
                client, self.gripper.body, finger_links, spec.insert_stiffness, damping
            )
        self.finger_of_link = {
            link: finger for finger, links in enumerate(self.gripper.finger_links) for link in links
        }

    # -- engine hooks of the protocol (gripopt.sim.protocol.ProtocolTrial) -------------

    def _interferes(self) -> bool:
        others = [self.object]  # the bodies a finger may not enter
        if self.support is not None:
            others.append(self.support)
        for body in others:
            # Hulls have no margin (bodies.HULL_MARGIN): distances are the true geometry's.
            points = world.closest_points(self.client, self.gripper.body, body, 0.0)
            if any(
                p.distance < -INTERFERENCE_TOLERANCE
                for p in points
                if p.link_a in self.finger_of_link and p.link_b != self.support_hull_link
            ):
                return True
        return False

    def _start_closing(self) -> None:
        self._notify()  # the renderer's first frame: the open fingers
        body = self.gripper.body
        world.drive(
            self.client,
            body,
            self.gripper.finger_joints,
            self.spec.closing_speed,
            self.spec.grip_force,
        )
        world.drive(
            self.client, body, (bodies.LIFT_JOINT, bodies.MOTION_JOINT), 0.0, world.CARRIAGE_FORCE
        )
        self.carriage_speeds = {"lift": 0.0, "motion": 0.0}

    def _finger_speed(self) -> float:
        return world.joint_state(
            self.client, self.gripper.body, self.gripper.finger_joints[0]
        ).velocity

    def _finger_gap(self) -> float | None:
        points = world.closest_points(
            self.client, self.gripper.body, self.object, self.spec.opening
        )
        distances = [p.distance for p in points if p.link_a in self.finger_of_link]
        if not distances:
            return None
        return min(distances)  # the true gap: hulls have no margin (bodies.HULL_MARGIN)

    def _advance_fingers(self, distance: float) -> None:
        body = self.gripper.body
        move = math.copysign(distance, self.spec.closing_speed)
        for joint in self.gripper.finger_joints:
            state = world.joint_state(self.client, body, joint)
            world.reset_joint(self.client, body, joint, state.position + move, state.velocity)

    def _set_gravity(self, is_on: bool) -> None:
        world.set_gravity(self.client, is_on)

    def _set_step_time(self, step_time: float) -> None:
        world.set_timestep(self.client, step_time)
        # How far apart a contact point is solved scales with the step.
        distance = solved_contact_distance(self.spec, step_time)
        finger_links = [*self.gripper.finger_links[0], *self.gripper.finger_links[1]]
        world.set_solved_contact_distance(self.client, self.gripper.body, finger_links, distance)
        if self.support is not None:
            world.set_solved_contact_distance(self.client, self.support, [-1], distance)

    def _drive_carriage(self, axis: str, speed: float) -> None:
        if self.carriage_speeds[axis] == speed:
            return  # a motor keeps its target: through a cruise nothing is to be set
        self.carriage_speeds[axis] = speed
        joint = bodies.LIFT_JOINT if axis == "lift" else bodies.MOTION_JOINT
        world.drive(self.client, self.gripper.body, (joint,), speed, world.CARRIAGE_FORCE)

    def _touched_fingers(self) -> set[int]:
        return {self.finger_of_link[c.link_b] for c in self._finger_contacts()}

    # -- stepping and monitoring -------------------------------------------------------

    def _step(self) -> None:
        world.step(self.client)
        self.n_steps += 1
        self._check()
        self._notify()

    def _notify(self) -> None:
        if self.on_step is not None:
            self.on_step(self.client, self.sim_time(), self._tcp())

    def _check(self) -> None:
        """Raise :class:`InvalidSimulation` when the simulation has left the physical."""
        # Runs every step: plain floats, no numpy or named tuples (they doubled its cost).
        client = self.client
        position, orientation = self.object_pose = world.base_pose(client, self.object)
        linear, angular = world.base_velocity(client, self.object)
        values = (*position, *orientation, *linear, *angular)
        if not all(map(math.isfinite, values)) or math.hypot(*linear) > self.spec.max_speed:
            raise InvalidSimulation
        distance = world.min_contact_distance(client, self.object, self.gripper.body)
        if distance is not None:
            self.max_penetration = max(self.max_penetration, -distance)
            if not math.isfinite(distance) or -distance > self.spec.max_penetration:
                raise InvalidSimulation

    def _tcp(self) -> world.Pose:
        return world.link_pose(self.client, self.gripper.body, bodies.TCP_LINK)

    def _object_in_tcp(self) -> np.ndarray:
        pose = world.relative(self._tcp(), world.base_pose(self.client, self.object))
        return world.pose_array(pose)

    def _has_slipped(self) -> bool:
        """Slipped past ``drop_distance`` from measurement 1 (uses the pose of this step)."""
        pose = world.relative(self._tcp(), self.object_pose)
        return math.dist(pose.position, self.position_after_close) > self.spec.drop_distance

    def _is_at_rest(self) -> bool:
        linear, angular = world.base_velocity(self.client, self.object)
        tcp_linear, tcp_angular = world.link_velocity(
            self.client, self.gripper.body, bodies.TCP_LINK
        )
        return (
            math.dist(linear, tcp_linear) < REST_SPEED
            and math.dist(angular, tcp_angular) < REST_ANGULAR_SPEED
        )

    def _finger_contacts(self) -> list[world.Contact]:
        points = world.contacts(self.client, self.object, self.gripper.body)
        return [
            p
            for p in points
            if p.link_b in self.finger_of_link
            and p.distance <= CONTACT_DISTANCE
            and p.normal_force > 0
        ]

    # -- result ------------------------------------------------------------------------

    def _part_contacts(self):
        contacts = self._finger_contacts()
        if not contacts:
            return None
        pose = world.base_pose(self.client, self.object)
        rotation = world.rotation_matrix(pose.orientation)
        world_points = np.array([c.position_on_a for c in contacts])
        # normal_on_b points from the finger (B) towards the object (A): into it.
        return (
            (world_points - np.array(pose.position)) @ rotation,
            np.array([c.normal_on_b for c in contacts]) @ rotation,
            np.array([c.normal_force for c in contacts]),
            np.array([self.finger_of_link[c.link_b] for c in contacts]),
        )

    def _finger_opening(self) -> float:
        q = world.joint_state(self.client, self.gripper.body, self.gripper.finger_joints[0])
        return self.spec.opening - q.position


def solved_contact_distance(spec: TrialSpec, timestep: float) -> float:
    """m, how far apart a contact point may be and still be solved: the faster of
    :data:`SOLVED_APPROACH_SPEED` and :data:`SOLVED_CLOSING_FACTOR` times the fingers'
    speed towards each other, over one step."""
    closing = 2.0 * abs(spec.closing_speed)
    return max(SOLVED_APPROACH_SPEED, SOLVED_CLOSING_FACTOR * closing) * timestep


def _reachable_pieces(spec: TrialSpec, object_pose: np.ndarray) -> tuple[np.ndarray, ...]:
    """The object's convex pieces the fingers can touch during the trial.

    A piece is kept when its bounding box at the start pose, in the TCP frame, comes
    within :data:`PIECE_MARGIN` of the band the fingers sweep while closing (their
    pieces' extent across the width y and along the approach z; along x the stroke
    covers everything). The pieces dropped carry no mass (the body's mass and inertia
    are the spec's) and, beyond the margin, meet no finger unless the part has moved
    that far relative to the fingers; a part that has no piece in reach keeps them all.
    """
    rotation = world.rotation_matrix(tuple(object_pose[3:]))
    fingers = [np.asarray(h, dtype=float) for h in spec.finger_hulls]
    fingers += [
        np.asarray(h, dtype=float) * (-1.0, -1.0, 1.0)  # right finger: 180 deg about z
        for h in (spec.right_finger_hulls or spec.finger_hulls)
    ]
    points = np.concatenate(fingers)
    low = points.min(axis=0)[1:] - PIECE_MARGIN
    high = points.max(axis=0)[1:] + PIECE_MARGIN
    kept = []
    for hull in spec.object_shape.hulls:
        in_tcp = np.asarray(hull, dtype=float) @ rotation.T + object_pose[:3]
        if np.all(in_tcp.max(axis=0)[1:] >= low) and np.all(in_tcp.min(axis=0)[1:] <= high):
            kept.append(hull)
    return tuple(kept) if kept else tuple(spec.object_shape.hulls)
