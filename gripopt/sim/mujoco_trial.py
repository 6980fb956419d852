"""One grasp trial in MuJoCo: the second engine behind the same interface (docs/concepts.md).

``run_trial(spec) -> TrialResult`` runs the protocol of
:class:`gripopt.sim.protocol.ProtocolTrial` (the same phases, constants, speed profiles,
cruise skipping and classification as pybullet's) with MuJoCo's contact solver, so every
verdict of pybullet can be checked against an independently written engine. A trial is a
pure function of its spec: the model is compiled from an XML string built from the
spec's numbers (``repr`` floats, so nothing is rounded), MuJoCo steps deterministically,
and the same spec gives the same result bit for bit in any process (only ``wall_time``
differs).

The world -- its bodies, joints, drives and contact parameters -- is
:mod:`gripopt.sim.mujoco_world`; this module runs the protocol in it and holds the stick
state.

Static friction (the stick state, docs/decisions.md): MuJoCo's friction is a soft
constraint without a position term, so a part that friction holds still creeps. On rigid
fingers a part that rests relative to the TCP frame with the fingers, touches both and
nothing else, and whose contacts can carry the load of moving with the gripper within their
friction cones (:func:`gripopt.sim.static_friction.can_hold`) is welded to the TCP frame
until that load is more than friction holds; while welded its contacts only press.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence

import mujoco
import numpy as np

from gripopt.sim import mujoco_world
from gripopt.sim.mujoco_world import WXYZ_FROM_XYZW, model_xml
from gripopt.sim.protocol import (
    CONTACT_DISTANCE,
    INTERFERENCE_TOLERANCE,
    REST_ANGULAR_SPEED,
    REST_SPEED,
    REST_TIME,
    InvalidSimulation,
    ProtocolTrial,
    Watch,
    with_half_step_retry,
)
from gripopt.sim.spec import TrialResult, TrialSpec
from gripopt.sim.static_friction import can_hold

GRAVITY = 9.81
"""m/s^2, along world -z (as in pybullet's world)."""

STICK = True
"""The stick state (static friction, see ``_Trial._update_stick``) on rigid fingers. The
docs' sweeps of MuJoCo's soft friction switch it off to measure that friction alone."""

STUCK_CONDIM = 1
"""Finger contacts while the stick state holds the part: they only press (see
``_Trial._set_stuck``). ``FINGER_CONDIM`` would keep their sliding friction on, the
variant ``python benchmarks/stick_state.py`` measures against."""

END_STOP_TOLERANCE = 1.0e-5
"""m: a finger this close to its end stop rests on it (the stop takes part of the grip)."""

_FINGER_OBJECT = 3  # sums of the geom roles of a finger-object pair (see _Trial)
_OBJECT_OTHER = 6  # and of an object-support pair

_XYZW_FROM_WXYZ = (1, 2, 3, 0)


def _acceleration_demand(load: tuple[float, float, float]) -> tuple[float, float, float]:
    """m/s^2 in the world: what the contacts must accelerate a part stuck to the TCP frame
    by, from a load (lift and motion carriage accelerations, gravity's z): the TCP's
    acceleration (the lift along +z, the motion along -y) less gravity's."""
    lift, motion, gravity = load
    return (0.0, -motion, lift - gravity)


def version() -> str:
    """MuJoCo's version string (part of every evaluation key that uses this engine)."""
    return str(mujoco.__version__)


def run_trial(spec: TrialSpec, watch: Watch | None = None) -> TrialResult:
    """Simulate one grasp trial (docs/concepts.md) in MuJoCo.

    Parameters
    ----------
    spec : TrialSpec
    watch : callable or None
        A watcher of each attempt (:data:`gripopt.sim.protocol.Watch`; see :func:`simulate`).

    Returns
    -------
    TrialResult
        ``"invalid"`` (never an exception) when the simulation blew up at the spec's
        timestep and again at half of it.
    """
    return with_half_step_retry(lambda timestep: simulate(spec, timestep, watch), spec.timestep)


def run_trials(specs: Sequence[TrialSpec]) -> list[TrialResult]:
    """``[run_trial(s) for s in specs]`` (a MuJoCo model is compiled per trial anyway)."""
    return [run_trial(spec) for spec in specs]


def simulate(spec: TrialSpec, timestep: float, watch: Watch | None = None) -> TrialResult:
    """Run the trial protocol once at ``timestep`` (s), without the invalid-retry.

    ``watch(attempt)`` is called as each phase starts and after every step
    (:data:`gripopt.sim.protocol.Watch`); the attempt's MuJoCo handles are ``model`` and
    ``data``, ``finger_of_geom`` (finger geom -> finger), ``object_geoms`` and
    ``is_stuck`` (the stick state holds the part).
    """
    start = time.perf_counter()
    try:
        trial = _Trial(spec, timestep)
    except ValueError as error:  # MuJoCo refused the model (e.g. a degenerate piece)
        raise ValueError(f"MuJoCo could not build the trial's world: {error}") from error
    return trial.run_attempt(watch, start)


# -- the trial ----------------------------------------------------------------------------


class _Trial(ProtocolTrial):
    """The state of one attempt: model, data, clock, measurements."""

    def __init__(self, spec: TrialSpec, timestep: float) -> None:
        super().__init__(spec, timestep)
        self.model = mujoco.MjModel.from_xml_string(model_xml(spec, timestep))
        self.data = mujoco.MjData(self.model)
        m = self.model
        body = {
            name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
            for name in ("object", "tcp", "left", "right")
        }
        self.object_body, self.tcp_body = body["object"], body["tcp"]
        joint = {
            name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            for name in ("lift", "motion", "left", "right", "object")
        }
        self.lift_dof = int(m.jnt_dofadr[joint["lift"]])
        self.motion_dof = int(m.jnt_dofadr[joint["motion"]])
        self.finger_dof = int(m.jnt_dofadr[joint["left"]])
        self.finger_qpos = int(m.jnt_qposadr[joint["left"]])
        self.right_qpos = int(m.jnt_qposadr[joint["right"]])
        self.right_dof = int(m.jnt_dofadr[joint["right"]])
        self.object_qpos = int(m.jnt_qposadr[joint["object"]])
        self.object_dof = int(m.jnt_dofadr[joint["object"]])
        self.finger_of_geom = {
            g: (0 if m.geom_bodyid[g] == body["left"] else 1)
            for g in range(m.ngeom)
            if m.geom_bodyid[g] in (body["left"], body["right"])
        }
        self.object_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] == body["object"]}
        self._finger_geoms = np.array(sorted(self.finger_of_geom), dtype=int)
        self._object_radius = max(
            float(np.linalg.norm(m.geom_pos[g])) + float(m.geom_rbound[g])
            for g in self.object_geoms
        )
        self.support_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "support")
        self.actuator = {
            name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            for name in ("lift", "motion", "left", "right")
        }
        # The stick state (docs/decisions.md): a weld of the part to the TCP frame,
        # switched on while the part rests in a grasp its contacts can hold by friction.
        self._stick = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, "stick")
        # On rigid fingers only: a compliant insert's contacts deflect under load, which a
        # weld would remove.
        self._tracks_stick = STICK and spec.insert_stiffness is None
        self._stuck = False
        self._stuck_contacts: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._stuck_holds: dict[tuple[float, float, float], bool] = {}  # load -> held
        self._refused_load: tuple[float, float, float] | None = None
        self._next_attempt = 0
        self._carriage_speed = {"lift": 0.0, "motion": 0.0}
        # The load of moving with the TCP frame in this step: the carriages' accelerations
        # (m/s^2, rounded: the steps of one speed ramp differ in their last bits) and
        # gravity's z.
        self._acceleration = {"lift": 0.0, "motion": 0.0}
        self._load = (0.0, 0.0, 0.0)
        if spec.support_z is not None:
            self._set_gravity(True)
        # Role of every geom (finger 1, object 2, other 4): a pair's sum is 3 only for a
        # finger-object contact.
        self._geom_role = np.full(m.ngeom, 4, dtype=np.int64)
        self._geom_role[list(self.finger_of_geom)] = 1
        self._geom_role[list(self.object_geoms)] = 2
        mujoco.mj_forward(m, self.data)
        # Views into MuJoCo's buffers, read after every step: each lookup through `data`
        # costs ~0.3 us, and a step of these small scenes only ~15 us.
        data = self.data
        self._bad_qacc = data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)]
        self._object_q = data.qpos[self.object_qpos : self.object_qpos + 7]
        self._object_v = data.qvel[self.object_dof : self.object_dof + 6]
        self._object_x = data.xpos[self.object_body]
        self._tcp_x = data.xpos[self.tcp_body]
        # The carriages slide and never turn the TCP frame: its rotation is constant.
        self._tcp_matrix = data.xmat[self.tcp_body].reshape(3, 3).copy()

    # -- engine hooks of the protocol (gripopt.sim.protocol.ProtocolTrial) -------------

    def _set_gravity(self, is_on: bool) -> None:
        self.model.opt.gravity[:] = (0.0, 0.0, -GRAVITY if is_on else 0.0)
        self._update_load()

    def _set_step_time(self, step_time: float) -> None:
        # Rigid contacts stay as stiff as the step allows: their solref time constants
        # are below two of the longer steps, and MuJoCo raises them to two (refsafe).
        self.model.opt.timestep = step_time

    def _update_load(self) -> None:
        self._load = (
            self._acceleration["lift"],
            self._acceleration["motion"],
            float(self.model.opt.gravity[2]),
        )

    def _interferes(self) -> bool:
        data = self.data
        for i in range(data.ncon):
            contact = data.contact[i]
            pair = {int(contact.geom1), int(contact.geom2)}
            if not pair & set(self.finger_of_geom):
                continue
            others = pair - set(self.finger_of_geom)
            if (
                others & self.object_geoms or self.support_geom in others
            ) and contact.dist < -INTERFERENCE_TOLERANCE:
                return True
        return False

    def _start_closing(self) -> None:
        # Each finger pushes with the grip force; its damping caps the speed (model_xml).
        direction = 1.0 if self.spec.closing_speed >= 0 else -1.0
        self.data.ctrl[self.actuator["left"]] = direction * self.spec.grip_force
        self.data.ctrl[self.actuator["right"]] = direction * self.spec.grip_force

    def _finger_speed(self) -> float:
        return float(self.data.qvel[self.finger_dof])

    def _finger_gap(self) -> float | None:
        reach = float(self.spec.opening)
        gaps = [
            mujoco.mj_geomDistance(self.model, self.data, finger, part, reach, None)
            for finger in self.finger_of_geom
            for part in self.object_geoms
        ]
        gap = min(gaps, default=reach)
        return None if gap >= reach else float(gap)

    def _advance_fingers(self, distance: float) -> None:
        # Both finger joints close towards +x of their own frames (model_xml).
        # Positions only: the gear's soft equality holds the joints a little apart while
        # the fingers of unequal masses accelerate, and setting both speeds to the
        # closing speed once made a box land in one finger only, where the whole approach
        # lands it in both (tests/sim/test_trial.py, a right finger unlike the left).
        move = math.copysign(distance, self.spec.closing_speed)
        for qpos in (self.finger_qpos, self.right_qpos):
            self.data.qpos[qpos] += move
        mujoco.mj_forward(self.model, self.data)

    def _drive_carriage(self, axis: str, speed: float) -> None:
        # The servo reaches a new speed within the step: its acceleration for the stick.
        acceleration = round((speed - self._carriage_speed[axis]) / self.step_time, 6)
        self._carriage_speed[axis] = speed
        if acceleration != self._acceleration[axis]:
            self._acceleration[axis] = acceleration
            self._update_load()
        self.data.ctrl[self.actuator[axis]] = speed

    def _touched_fingers(self) -> set[int]:
        return {self.finger_of_geom[g] for g, *_ in self._finger_contacts()}

    # -- stepping and monitoring -------------------------------------------------------

    def _step(self) -> None:
        if self._tracks_stick:
            self._update_stick()
        mujoco.mj_step(self.model, self.data)
        if self._load[:2] != (0.0, 0.0):  # the carriages reached their speeds
            self._acceleration = {"lift": 0.0, "motion": 0.0}
            self._update_load()
        self.n_steps += 1
        self._check()

    # -- the stick state ---------------------------------------------------------------

    def _update_stick(self) -> None:
        """Stick a part that rests where friction can hold it; let it slip when not.

        MuJoCo's friction is a soft constraint without a position term: a part that needs
        friction to stay put creeps at a speed set by the constraint's regularisation,
        however far inside the friction cone its contact forces are (docs/decisions.md).
        The stick state is static friction: a weld of the part to the TCP frame, on while
        the part and the fingers rest relative to it (from the close on), the part touches
        both fingers and nothing else, and :func:`can_hold` finds contact forces within
        friction that carry the load of moving with the gripper; off as soon as that load
        is more than friction holds. A stuck part's contacts stay where they are and its
        load changes only with the carriages' accelerations and gravity, so each load is
        checked once per stick; a refused stick is retried when the load changes or after
        :data:`REST_TIME`.
        """
        load = self._load
        if self._stuck:
            held = self._stuck_holds.get(load)
            if held is None:
                held = self._stuck_holds[load] = self._between_held_loads(load) or self._can_hold(
                    self._stuck_contacts, load
                )
            if not held:
                self._set_stuck(False)
                self._refuse(load)
            return
        if not self.data.ncon or (self.n_steps < self._next_attempt and load == self._refused_load):
            return
        if (
            abs(self._finger_speed()) >= REST_SPEED
            or not self._contacts_rest()
            or not self._rests_in_both_fingers()
        ):
            return
        contacts = self._contact_geometry()
        if self._can_hold(contacts, load):
            self._stuck_contacts, self._stuck_holds = contacts, {load: True}
            self._set_stuck(True)
        else:
            self._refuse(load)

    def _refuse(self, load: tuple[float, float, float]) -> None:
        """No stick under ``load`` until it changes or :data:`REST_TIME` has passed."""
        self._refused_load = load
        self._next_attempt = self.n_steps + max(1, self._n_steps(REST_TIME))

    def _between_held_loads(self, load: tuple[float, float, float]) -> bool:
        """``load`` lies between two loads this stick holds, so it holds it too: the loads
        a set of contacts can hold are convex (the lift's all lie on one line)."""
        held = [
            _acceleration_demand(other) for other, is_held in self._stuck_holds.items() if is_held
        ]
        x = _acceleration_demand(load)
        for i, a in enumerate(held):
            for b in held[i + 1 :]:
                d = [bj - aj for aj, bj in zip(a, b)]
                offset = [xj - aj for aj, xj in zip(a, x)]
                t = sum(o * dj for o, dj in zip(offset, d)) / sum(dj * dj for dj in d)
                miss = math.dist(offset, [t * dj for dj in d])
                if 0.0 <= t <= 1.0 and miss <= 1e-9 * (1.0 + math.hypot(*x)):
                    return True
        return False

    def _set_stuck(self, is_stuck: bool) -> None:
        if is_stuck:  # weld the part where it is now: its pose in the TCP frame
            pose = self._object_in_tcp()
            self.model.eq_data[self._stick, 3:6] = pose[:3]
            self.model.eq_data[self._stick, 6:10] = pose[3:][list(WXYZ_FROM_XYZW)]
        self.data.eq_active[self._stick] = int(is_stuck)
        # The weld is the static friction. The contacts' sliding friction would close a
        # loop of internal forces with it that pushes the fingers open until they bounce
        # off the part (benchmarks/stick_state.py), so a stuck part's contacts only press.
        self.model.geom_condim[self._finger_geoms] = (
            STUCK_CONDIM if is_stuck else mujoco_world.FINGER_CONDIM
        )
        self._stuck = is_stuck

    @property
    def is_stuck(self) -> bool:
        """Whether the stick state holds the part now (public: a watcher reads it)."""
        return self._stuck

    def _contacts_rest(self) -> bool:
        """The part's points in contact move slower than :data:`REST_SPEED` relative to the
        TCP frame: they would stick. (A part creeping about a contact can turn faster than
        the hold's :data:`REST_ANGULAR_SPEED` while its contacts barely move.)"""
        relative, turning = self._motion_in_tcp()
        linear = math.hypot(*relative)
        # Every point of the part lies within its bounding sphere: decide from the bounds
        # where they do, which is nearly always.
        if linear + turning * self._object_radius < REST_SPEED:
            return True
        if linear - turning * self._object_radius >= REST_SPEED:
            return False
        n = self.data.ncon
        # The free joint's angular velocity is in the body frame, its linear one in the world.
        omega = self.data.xmat[self.object_body].reshape(3, 3) @ self._object_v[3:]
        arms = np.asarray(self.data.contact.pos[:n]) - self._object_x
        speeds = np.asarray(relative) + np.cross(omega, arms)
        return bool(np.max(np.einsum("ij,ij->i", speeds, speeds)) < REST_SPEED**2)

    def _rests_in_both_fingers(self) -> bool:
        """Touches both fingers and nothing else (a support would share the load)."""
        data = self.data
        n = data.ncon
        near = np.asarray(data.contact.dist[:n]) <= CONTACT_DISTANCE
        pair = (self._geom_role[data.contact.geom1[:n]] + self._geom_role[data.contact.geom2[:n]])[
            near
        ]
        if np.any(pair == _OBJECT_OTHER):
            return False
        touching = pair == _FINGER_OBJECT
        geoms = np.concatenate(
            [data.contact.geom1[:n][near][touching], data.contact.geom2[:n][near][touching]]
        )
        return {self.finger_of_geom[g] for g in geoms.tolist() if g in self.finger_of_geom} == {
            0,
            1,
        }

    def _contact_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World points (relative to the part's centre), normals into the part and fingers
        of the finger-part contacts, pressing or not (the fingers may share the load
        differently than the soft contacts do now)."""
        contacts = list(self._finger_object_contacts())
        positions = self.data.contact.pos
        points = [positions[i] - self._object_x for i, _, _ in contacts]
        return (
            np.array(points).reshape(-1, 3),
            np.array([normal for *_, normal in contacts]).reshape(-1, 3),
            np.array([self.finger_of_geom[g] for _, g, _ in contacts], dtype=int),
        )

    def _can_hold(
        self, contacts: tuple[np.ndarray, np.ndarray, np.ndarray], load: tuple[float, float, float]
    ) -> bool:
        """Whether friction at ``contacts`` can give the part the load of moving with the
        TCP frame (the carriages' accelerations and gravity, see _update_stick)."""
        spec = self.spec
        force = spec.object_mass * np.array(_acceleration_demand(load))
        direction = 1.0 if spec.closing_speed >= 0 else -1.0
        closing_axis = direction * self._tcp_matrix[:, 0]
        stroke = float(self.data.qpos[self.finger_qpos])
        at_end_stop = (
            stroke >= spec.opening - END_STOP_TOLERANCE
            if direction > 0
            else stroke <= END_STOP_TOLERANCE
        )
        return can_hold(
            *contacts,
            np.array([closing_axis, -closing_axis]),
            spec.friction,
            spec.spinning_friction,
            2.0 * spec.grip_force,
            np.concatenate([force, np.zeros(3)]),
            at_end_stop=at_end_stop,
        )

    def _check(self) -> None:
        """Raise :class:`InvalidSimulation` when the simulation has left the physical."""
        # Runs every step: cached views and plain floats, the contact pairs sorted out only
        # when some contact is deeper than the deepest finger-object one so far.
        if self._bad_qacc.number:  # MuJoCo reset the state to recover
            raise InvalidSimulation
        v = self._object_v.tolist()
        if not math.isfinite(sum(self._object_q.tolist()) + sum(v)):
            raise InvalidSimulation
        if math.hypot(v[0], v[1], v[2]) > self.spec.max_speed:
            raise InvalidSimulation
        n = self.data.ncon
        if not n:
            return
        contact = self.data.contact
        distances = contact.dist[:n].tolist()
        deepest = min(distances)
        if math.isfinite(sum(distances)) and -deepest <= self.max_penetration:
            return  # no finger-object contact can be deeper than the deepest so far
        pair = self._geom_role[contact.geom1[:n]] + self._geom_role[contact.geom2[:n]]
        depths = contact.dist[:n][pair == _FINGER_OBJECT]
        if depths.size:
            depth = -float(depths.min())
            self.max_penetration = max(self.max_penetration, depth)
            if not math.isfinite(depth) or depth > self.spec.max_penetration:
                raise InvalidSimulation

    def _object_in_tcp(self) -> np.ndarray:
        data = self.data
        position = (self._object_x - self._tcp_x) @ self._tcp_matrix
        inverse = np.empty(4)
        mujoco.mju_negQuat(inverse, data.xquat[self.tcp_body])
        relative = np.empty(4)
        mujoco.mju_mulQuat(relative, inverse, data.xquat[self.object_body])
        return np.array([*position, *relative[list(_XYZW_FROM_WXYZ)]], dtype=float)

    def _has_slipped(self) -> bool:
        position = (self._object_x - self._tcp_x) @ self._tcp_matrix
        return math.dist(position, self.position_after_close) > self.spec.drop_distance

    def _is_at_rest(self) -> bool:
        relative, turning = self._motion_in_tcp()
        return math.hypot(*relative) < REST_SPEED and turning < REST_ANGULAR_SPEED

    def _motion_in_tcp(self) -> tuple[tuple[float, float, float], float]:
        """The part's velocity relative to the TCP frame (world axes, m/s) and its turning
        speed (rad/s; the TCP frame does not turn)."""
        v = self._object_v.tolist()
        qvel = self.data.qvel
        # TCP world velocity: the lift along world +z, the motion along world -y (TCP +y).
        relative = (v[0], v[1] + qvel[self.motion_dof], v[2] - qvel[self.lift_dof])
        return relative, math.hypot(v[3], v[4], v[5])

    def _finger_object_contacts(self) -> Iterator[tuple[int, int, np.ndarray]]:
        """(contact index, finger geom, world normal into the object) of every
        finger-object contact closer than :data:`CONTACT_DISTANCE`."""
        data = self.data
        for i in range(data.ncon):
            contact = data.contact[i]
            g1, g2 = int(contact.geom1), int(contact.geom2)
            if g1 in self.finger_of_geom and g2 in self.object_geoms:
                finger, sign = g1, 1.0  # frame normal points from geom1 (finger) to the object
            elif g2 in self.finger_of_geom and g1 in self.object_geoms:
                finger, sign = g2, -1.0
            else:
                continue
            if contact.dist <= CONTACT_DISTANCE:
                yield i, finger, sign * np.array(contact.frame[:3])

    def _finger_contacts(self) -> list[tuple[int, np.ndarray, np.ndarray, float]]:
        """(finger geom, world point, world normal into the object, normal force N) of the
        contacts that press."""
        found = []
        wrench = np.zeros(6)
        for i, finger, normal in self._finger_object_contacts():
            mujoco.mj_contactForce(self.model, self.data, i, wrench)
            if wrench[0] > 0:
                found.append((finger, np.array(self.data.contact.pos[i]), normal, float(wrench[0])))
        return found

    # -- result ------------------------------------------------------------------------

    def _part_contacts(self):
        contacts = self._finger_contacts()
        if not contacts:
            return None
        data = self.data
        rotation = data.xmat[self.object_body].reshape(3, 3)
        centre = data.xpos[self.object_body]
        return (
            (np.array([c[1] for c in contacts]) - centre) @ rotation,
            np.array([c[2] for c in contacts]) @ rotation,
            np.array([c[3] for c in contacts]),
            np.array([self.finger_of_geom[c[0]] for c in contacts]),
        )

    def _finger_opening(self) -> float:
        return self.spec.opening - float(self.data.qpos[self.finger_qpos])
