"""The engine-independent half of a grasp trial: the protocol's constants, the gripper's
speed profiles, cruise skipping and the protocol itself (docs/concepts.md).

Every engine (:mod:`gripopt.sim.trial` for pybullet, :mod:`gripopt.sim.mujoco_trial` for
MuJoCo) takes a :class:`TrialSpec` and returns a :class:`TrialResult` (both in
:mod:`gripopt.sim.spec`). Its trial class
derives from :class:`ProtocolTrial`, which runs the phases -- close, settle, lift, motion
sequence, cruise skipping, hold, classification -- once for both; the engine supplies
how to step, drive and measure. So only the contact solver differs.

Protocol and the decisions taken where docs/concepts.md leaves a choice:

0. World: z up, gravity -9.81 z. The TCP frame starts at the world origin, rotated
   180 deg about x (the gripper approaches from above). The object is placed at its
   (perturbed) pose in the TCP frame, at rest.
1. Interference, before any step: an open finger closer than
   :data:`INTERFERENCE_TOLERANCE` *into* the object or the support (true geometry)
   gives ``"interference"`` and no simulation.
2. Close: both fingers driven at ``closing_speed`` with force limit ``grip_force``
   (each finger pushes with it; a gear constraint keeps them symmetric; each engine
   builds this drive its own way, see its module),
   until the fingers stall (speed below :data:`STALL_SPEED_FRACTION` of the closing
   speed for :data:`STALL_TIME`) -- which includes the end stop, a joint limit where the
   inner faces meet at x = 0. **Without a support the part floats at its pose until
   grasped**: gravity is off during the close and switched on when the fingers have
   stalled, so the fingers -- not a fall -- decide where the part ends up (this is what
   self-alignment by a cutout means). With a support, gravity is on from the start and
   the part rests on the support while the fingers close. Then ``settle_time`` with the
   fingers squeezing and gravity on; **measurement 1**.
3. Carry: lift by ``lift_distance`` (trapezoidal speed, ``acceleration`` ramps), then
   the motion sequence if ``motion_distance > 0`` -- a move along **+y_TCP** (world
   horizontal, the finger width direction: the inertial load acts along the contact
   faces and must be carried by friction, the demanding case; along x the drive force
   would carry it), accelerating at ``acceleration`` and braking at
   ``motion_acceleration``, then the return at ``motion_acceleration`` both ways --
   then ``hold_time`` at rest. The carry ends early only when the part has slipped more
   than ``drop_distance`` from measurement 1 (lost anyway), or during the hold once the
   part has been at rest relative to the fingers for ``rest_time``. **Measurement 2**.
   With ``skip_cruise`` the constant-speed cruise of each move is cut short once the
   part has settled relative to the fingers (:mod:`gripopt.sim.cruise`): at constant
   velocity the gripper frame is inertial, the part's motion relative to the fingers is
   that of a hold, and every measurement is taken in the TCP frame, so the distance not
   travelled changes nothing. The move goes on with its braking ramp from the cruise
   speed; acceleration and braking are always simulated. A part that rocks in a steady
   cycle instead (``cruise.MAX_CYCLE``) has whole cycles of the cruise skipped: its
   relative motion is autonomous, so they bring it back to where it was. One that
   jitters within the drift budget of a fixed pose (``cruise.jitters_in_place``) has the
   rest of the cruise skipped.
4. Classify: ``"invalid"`` as soon as a pose/velocity is not finite, the part moves
   faster than ``max_speed`` or penetrates a finger deeper than ``max_penetration``
   (then the trial is re-run once at half the timestep); ``"failure"`` if the part
   slipped more than ``drop_distance`` between the measurements (position in the TCP
   frame) or touches a finger no more; else ``"held"``. A blown-up simulation never
   raises.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from gripopt.sim.cruise import cruise_steps, jitters_in_place, settled_cycle
from gripopt.sim.spec import TrialResult, TrialSpec

INTERFERENCE_TOLERANCE = 2.0e-4
"""m, penetration of the open fingers into object or support that is not interference."""

STALL_SPEED_FRACTION = 0.02
"""Fingers slower than this fraction of the closing speed count as stalled."""

STALL_TIME = 0.02
"""s, the fingers must stay stalled this long to end the close."""

MAX_APPROACH_JUMPS = 12
"""Jumps of the skipped free approach (``TrialSpec.approach_gap``): a slot's walls
inclined 45 deg to the closing direction leave 0.3 of the gap after each jump."""

CLOSE_TIME_FACTOR = 2.0
"""The close is given at most this many times the free-stroke time (plus 0.1 s)."""

REST_SPEED = 1.0e-3
"""m/s, part slower than this relative to the TCP (and :data:`REST_ANGULAR_SPEED`) is at rest."""

REST_ANGULAR_SPEED = 1.0e-2
"""rad/s, see :data:`REST_SPEED`."""

REST_TIME = TrialSpec.rest_time
"""s, the default rest window (``TrialSpec.rest_time``): the part must stay at rest this
long to end the hold early, and a cruise is sampled this often before it is cut short."""

CONTACT_DISTANCE = 1.0e-4
"""m, a finger-part point closer than this (the simulated surfaces) and with a
positive normal force is a contact (pybullet keeps manifold points up to 2 cm apart)."""

FINGER_DENSITY = 1240.0
"""kg/m^3, printed PLA: gives the finger pieces their mass (their momentum at impact)."""


def piece_volume(vertices: np.ndarray) -> float:
    """m^3 of the convex hull of a finger piece's vertices (n, 3) m; 0 if it is flat.

    Cached: every trial of a design builds the same pieces, and a 3-D hull per piece and
    trial showed in a profile of the magnet's trials (``py-spy record -- python
    benchmarks/trial_phases.py tasks/magnet.yaml 41``: about 2 % of their time).
    """
    vertices = np.ascontiguousarray(vertices, dtype=float)
    return _cached_piece_volume(vertices.tobytes(), vertices.shape)


@functools.lru_cache(maxsize=1024)
def _cached_piece_volume(data: bytes, shape: tuple[int, ...]) -> float:
    from scipy.spatial import ConvexHull

    try:
        return float(ConvexHull(np.frombuffer(data).reshape(shape)).volume)
    except Exception:  # flat or too few points: qhull refuses, the piece has no volume
        return 0.0


def trial_duration(spec: TrialSpec) -> float:
    """Upper bound (s) of the simulated time of a trial: every phase at full length."""
    lift = profile_time(spec.lift_distance, spec.lift_speed, spec.acceleration, spec.acceleration)
    motion = 0.0
    if spec.motion_distance > 0:
        motion = profile_time(
            spec.motion_distance, spec.motion_speed, spec.acceleration, spec.motion_acceleration
        ) + profile_time(
            spec.motion_distance,
            spec.motion_speed,
            spec.motion_acceleration,
            spec.motion_acceleration,
        )
    return close_time(spec) + spec.settle_time + lift + motion + spec.hold_time


def close_time(spec: TrialSpec) -> float:
    """s, the longest the close may take: the free stroke with a safety factor."""
    speed = max(abs(spec.closing_speed), 1e-6)
    return CLOSE_TIME_FACTOR * spec.opening / speed + 0.1


def profile_time(distance: float, speed: float, accel_start: float, accel_stop: float) -> float:
    """s, duration of a trapezoidal (or triangular) speed profile over ``distance`` m."""
    if distance <= 0 or speed <= 0:
        return 0.0
    peak = min(
        speed, math.sqrt(2.0 * distance * accel_start * accel_stop / (accel_start + accel_stop))
    )
    ramps = peak / accel_start + peak / accel_stop
    return ramps + (distance - 0.5 * peak * ramps) / peak


def speed_profile(
    distance: float, speed: float, accel_start: float, accel_stop: float, dt: float
) -> np.ndarray:
    """Target speed (m/s) per step of a move over ``distance`` (m).

    Trapezoidal: speed ramps up at ``accel_start`` and down at ``accel_stop`` (m/s^2),
    never a step change (a step is a ~50 m/s^2 spike that drops parts, docs/concepts.md);
    triangular when the distance is too short to reach ``speed``. Sampled at step
    midpoints, so the travelled distance is ``distance`` to O(speed dt) or better.
    """
    duration = profile_time(distance, speed, accel_start, accel_stop)
    if duration <= 0:
        return np.zeros(0)
    peak = min(
        speed, math.sqrt(2.0 * distance * accel_start * accel_stop / (accel_start + accel_stop))
    )
    t = (np.arange(int(math.ceil(duration / dt))) + 0.5) * dt
    return np.clip(np.minimum(accel_start * t, accel_stop * (duration - t)), 0.0, peak)


def friction_slip(spec: TrialSpec, grip_force: float, gravity: float = 9.81) -> float:
    """m, how far a part held by friction alone slides down between the measurements.

    The closed form of the friction-limit check (docs/concepts.md): a rigid part between two flat
    fingers, each pressing with ``grip_force`` and friction ``spec.friction`` (Coulomb,
    one coefficient for sticking and sliding), gravity along the lift. Relative to the
    fingers the part accelerates downwards at ``g + a(t) - 2 mu F / m`` while it slides
    (``a(t)`` the gripper's acceleration upwards: the lift's ramps) and sticks once that
    is negative and it has come to rest. Phases: settle (``settle_time``, measurement 1 at
    its end), lift ramp up, cruise, ramp down, hold (``hold_time``); no motion sequence.

    Parameters
    ----------
    spec : TrialSpec
        Its mass, friction, lift profile, settle and hold times.
    grip_force : float, N
        Each finger's normal force.
    gravity : float, m/s^2

    Returns
    -------
    float, m
        Slide between the end of the settle and the end of the hold.
    """
    grip = 2.0 * spec.friction * grip_force / spec.object_mass  # m/s^2 friction can carry
    peak = min(spec.lift_speed, math.sqrt(spec.lift_distance * spec.acceleration))
    ramp = peak / spec.acceleration if peak > 0 else 0.0
    cruise = (spec.lift_distance - peak * ramp) / peak if peak > 0 else 0.0
    phases = [
        (spec.settle_time, 0.0, False),
        (ramp, spec.acceleration, True),
        (cruise, 0.0, True),
        (ramp, -spec.acceleration, True),
        (spec.hold_time, 0.0, True),
    ]
    speed, slide = 0.0, 0.0  # downwards, relative to the fingers
    for duration, lift_acceleration, counts in phases:
        drive = gravity + lift_acceleration  # what friction must carry, m/s^2
        if speed <= 0.0 and drive <= grip:
            continue  # sticks the whole phase
        rate = drive - grip  # while sliding
        t_end = duration if rate >= 0 else min(duration, speed / -rate)
        distance = speed * t_end + 0.5 * rate * t_end**2
        speed = max(0.0, speed + rate * t_end)
        if counts:
            slide += distance
    return slide


PHASES = ("close", "settle", "carry", "hold", "end")
"""The phases a watcher sees (:data:`Watch`), in order: the close (from the fingers' start),
the settle before measurement 1, the carry (lift and motion sequence), the hold, and the
end (measurement 2 taken). A slip ends the carry or the hold early; an interference ends
the trial before the close, a blow-up at any step: the watcher then sees no ``"end"``."""

Watch = Callable[["ProtocolTrial"], None]
"""``watch(attempt)``, the one way to look inside a running trial (the measurement scripts
of ``benchmarks/`` do): called with the engine's attempt as each phase of :data:`PHASES`
starts (``attempt.phase``; then ``n_steps == phase_start``) and after every step. A
watcher reads the attempt through its public names: ``phase``, ``phase_start``,
``spec``, ``timestep``, ``n_steps``, the measurements, the methods under "what a watcher
reads" below and the engine's own handles (each engine's ``simulate`` lists them). One
that only reads leaves the trial bit-identical; one that changes the engine's world
measures another protocol, which is its business."""


class InvalidSimulation(Exception):
    """The simulation blew up: an engine's hook raises it, and the engine's ``simulate``
    turns it into an ``"invalid"`` result (it never leaves the engines)."""


def with_half_step_retry(attempt: Callable[[float], TrialResult], timestep: float) -> TrialResult:
    """``attempt(timestep)``, and where that blew up ``attempt(timestep / 2)``: a trial's
    result (``"invalid"`` only when both did), with the wall time of both attempts."""
    start = time.perf_counter()
    result = attempt(timestep)
    if result.status == "invalid":
        result = attempt(0.5 * timestep)
    return replace(result, wall_time=time.perf_counter() - start)


class ProtocolTrial:
    """The protocol of one attempt (close, settle, carry, classify), for every engine.

    An engine's trial class derives from it, calls its ``__init__`` (the spec, the
    timestep, the clock and the measurements) from its own, which builds the engine's
    world, and supplies the hooks below; :meth:`run_attempt` then runs the protocol
    (:meth:`run`) and gives the attempt's result. The phases and their ending rules exist
    once, here, so the engines cannot drift apart in anything but physics. A hook raises
    :class:`InvalidSimulation` when the simulation blows up; the result (:meth:`result`)
    is assembled here from the two hooks that read contacts and opening.
    """

    spec: TrialSpec
    timestep: float
    n_steps: int
    max_penetration: float
    pose_after_close: np.ndarray
    pose_after_motion: np.ndarray
    position_after_close: tuple[float, float, float]  # set with measurement 1
    phase: str = "start"
    """The running phase, one of :data:`PHASES` once the close has started."""
    phase_start: int = 0
    """``n_steps`` when the running phase started: a watcher called with ``n_steps`` equal
    to it sees the phase start, not a step."""
    watch: Watch | None = None
    """The attempt's watcher (:data:`Watch`), set by :meth:`run_attempt`; None = none."""
    step_time: float
    """s, the step now: ``timestep`` until the carry, then the carry's (``carry_timestep``)."""
    carry_timestep: float
    """s, the carry's step: the spec's ``carry_timestep`` scaled as ``timestep`` is (a
    retry at half the step halves both); ``timestep`` where the spec sets none."""
    carry_start: int | None = None
    """``n_steps`` when the carry's own step took over; None while the step is ``timestep``."""

    def __init__(self, spec: TrialSpec, timestep: float) -> None:
        self.spec = spec
        self.timestep = self.step_time = timestep
        self.carry_timestep = (
            timestep
            if spec.carry_timestep is None
            else spec.carry_timestep * (timestep / spec.timestep)
        )
        self.n_steps = 0
        self.max_penetration = 0.0  # m, the deepest finger-object penetration so far
        self.pose_after_close = np.full(7, np.nan)  # measurement 1, NaN until taken
        self.pose_after_motion = np.full(7, np.nan)  # measurement 2

    # -- engine hooks -----------------------------------------------------------------

    def _part_contacts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """The fingers' contacts on the part, in the part's frame: points (m), normals
        (into the part), normal forces (N) and the finger of each (0 left, 1 right);
        None without any."""
        raise NotImplementedError

    def _finger_opening(self) -> float:
        """m, the final distance of the left inner face from x = 0 (``finger_opening``)."""
        raise NotImplementedError

    def _interferes(self) -> bool:
        """An open finger deeper than :data:`INTERFERENCE_TOLERANCE` in object or support."""
        raise NotImplementedError

    def _start_closing(self) -> None:
        """Drive both fingers closed (grip force, closing speed); carriages held still."""
        raise NotImplementedError

    def _finger_speed(self) -> float:
        """m/s, the left finger's joint speed."""
        raise NotImplementedError

    def _finger_gap(self) -> float | None:
        """m, the smallest distance between a finger and the part now (true geometry);
        None when no finger piece is within the stroke of the part."""
        raise NotImplementedError

    def _advance_fingers(self, distance: float) -> None:
        """Move both fingers ``distance`` (m) closer to the part at once, keeping their
        speed."""
        raise NotImplementedError

    def _set_gravity(self, is_on: bool) -> None:
        raise NotImplementedError

    def _set_step_time(self, step_time: float) -> None:
        """Step by ``step_time`` (s) from now on (:attr:`step_time` is set by the caller)."""
        raise NotImplementedError

    def _drive_carriage(self, axis: str, speed: float) -> None:
        """Set the target speed (m/s) of the ``"lift"`` or ``"motion"`` carriage."""
        raise NotImplementedError

    def _step(self) -> None:
        """One timestep, then the blow-up checks (they raise)."""
        raise NotImplementedError

    def _object_in_tcp(self) -> np.ndarray:
        """(7,) pose of the object in the TCP frame: position m, quaternion (x, y, z, w)."""
        raise NotImplementedError

    def _has_slipped(self) -> bool:
        """Slipped past ``drop_distance`` from measurement 1."""
        raise NotImplementedError

    def _is_at_rest(self) -> bool:
        """Slower than :data:`REST_SPEED` and :data:`REST_ANGULAR_SPEED` relative to the TCP."""
        raise NotImplementedError

    def _touched_fingers(self) -> set[int]:
        """Fingers (0 left, 1 right) with a contact on the object now."""
        raise NotImplementedError

    def _check(self) -> None:
        """The blow-up checks after a step (raise :class:`InvalidSimulation`)."""
        raise NotImplementedError

    # -- what a watcher reads (public: the protocol's hooks above stay its own) ----------

    def finger_speed(self) -> float:
        """m/s, the left finger's joint speed now."""
        return self._finger_speed()

    def object_in_tcp(self) -> np.ndarray:
        """(7,) pose of the object in the TCP frame now: position m, quaternion (x, y, z, w)."""
        return self._object_in_tcp()

    def touched_fingers(self) -> set[int]:
        """Fingers (0 left, 1 right) with a contact on the object now."""
        return self._touched_fingers()

    def finger_gap(self) -> float | None:
        """m, the smallest distance between a finger and the part now (true geometry);
        None with no finger within the stroke of it."""
        return self._finger_gap()

    def is_at_rest(self) -> bool:
        """Whether the object rests relative to the TCP now (:data:`REST_SPEED`)."""
        return self._is_at_rest()

    def check(self) -> None:
        """Run the blow-up checks that follow every step on the state now (they raise when
        it has left the physical); for timing them."""
        self._check()

    def has_slipped(self) -> bool:
        """Whether the object has slipped past ``drop_distance`` from measurement 1 (the
        check of every carry step; from the carry on)."""
        return self._has_slipped()

    # -- the protocol -----------------------------------------------------------------

    def run_attempt(self, watch: Watch | None, start: float) -> TrialResult:
        """Run the protocol once, ``watch`` watching, and the attempt's result: a blow-up
        (:class:`InvalidSimulation`) gives ``"invalid"``. ``start`` is the
        ``time.perf_counter()`` at which the attempt began (its world built since)."""
        self.watch = watch
        try:
            status = self.run()
        except InvalidSimulation:
            status = "invalid"
        return self.result(status, time.perf_counter() - start)

    def result(self, status: str, wall_time: float) -> TrialResult:
        """The attempt's result: the contacts where the part was grasped at all, the
        fingers' opening wherever the simulation did not blow up."""
        points = normals = np.zeros((0, 3))
        forces = np.zeros(0)
        fingers = np.zeros(0, dtype=int)
        opening = float("nan")
        if status not in ("interference", "invalid"):
            contacts = self._part_contacts()
            if contacts is not None:
                points, normals, forces, fingers = contacts
        if status != "invalid":
            opening = self._finger_opening()
        return TrialResult(
            status=status,
            pose_after_close=self.pose_after_close,
            pose_after_motion=self.pose_after_motion,
            contact_points=points,
            contact_normals=normals,
            contact_forces=forces,
            contact_finger=fingers,
            max_penetration=float(self.max_penetration),
            finger_opening=float(opening),
            sim_time=self.sim_time(),
            n_steps=self.n_steps,
            timestep=self.timestep,
            wall_time=wall_time,
        )

    def sim_time(self) -> float:
        """s simulated so far."""
        if self.carry_start is None:
            return self.n_steps * self.timestep
        return (
            self.carry_start * self.timestep
            + (self.n_steps - self.carry_start) * self.carry_timestep
        )

    def run(self) -> str:
        """Status of the trial: "held", "failure" or "interference" (invalid raises)."""
        if self._interferes():
            return "interference"
        self._close()
        self._set_gravity(True)
        self._enter("settle")
        self._advance(self.spec.settle_time)
        self.pose_after_close = self._object_in_tcp()
        # Plain floats: the slip check compares against them at every step of the carry.
        self.position_after_close = tuple(self.pose_after_close[:3].tolist())
        self._enter("carry")
        if self.carry_timestep != self.timestep:
            # The grasp has settled: the carry may take longer steps (evaluation.carry_timestep).
            self.step_time, self.carry_start = self.carry_timestep, self.n_steps
            self._set_step_time(self.carry_timestep)
        carry_status = self._carry()
        self.pose_after_motion = self._object_in_tcp()
        self._enter("end")
        if carry_status == "failure":
            return "failure"
        slip = np.linalg.norm(self.pose_after_motion[:3] - self.pose_after_close[:3])
        if slip > self.spec.drop_distance:
            return "failure"
        return "held" if self._touched_fingers() == {0, 1} else "failure"

    def _close(self) -> None:
        """Close until the fingers have stalled for :data:`STALL_TIME`, or time is up."""
        spec = self.spec
        self._start_closing()
        self._enter("close")
        n_close = self._n_steps(close_time(spec))
        if spec.approach_gap is not None:
            n_close -= self._skip_approach(n_close)
        watch = self.watch  # a local: looked up at every step
        n_stall = max(1, self._n_steps(STALL_TIME))
        stall_speed = STALL_SPEED_FRACTION * abs(spec.closing_speed)
        n_slow = 0
        for _ in range(n_close):
            self._step()
            if watch is not None:
                watch(self)
            n_slow = n_slow + 1 if abs(self._finger_speed()) <= stall_speed else 0
            if n_slow >= n_stall:
                return

    def _skip_approach(self, n_budget: int) -> int:
        """Move the fingers over their free approach to ``approach_gap`` from the part,
        by whole steps of the closing speed (where a step of the close would have them);
        the steps of the close it simulated on the way.

        A part on a support first comes to rest on it: until it has rested for a rest
        window (or a finger touched it), the close is simulated as it is. Then nothing
        moves but the fingers, at their closing speed, until one touches the part, which
        is what the jump leaves out. Each jump is the gap less ``approach_gap``: a finger
        moved by s comes at most s closer to the part, so no jump reaches it, and on a
        wall the fingers meet at a slant, the gap shrinks slower than the fingers move,
        so the jump repeats until it is less than a step (at most
        :data:`MAX_APPROACH_JUMPS` times).
        """
        n_steps = 0
        if self.spec.support_z is not None:
            watch = self.watch
            n_rest, n_still = max(1, self._n_steps(self.spec.rest_time)), 0
            while n_still < n_rest:
                if n_steps >= n_budget or self._touched_fingers():
                    return n_steps
                self._step()
                if watch is not None:
                    watch(self)
                n_steps += 1
                n_still = n_still + 1 if self._is_at_rest() else 0
        step = abs(self.spec.closing_speed) * self.step_time
        for _ in range(MAX_APPROACH_JUMPS):
            gap = self._finger_gap()
            if gap is None or step <= 0:
                break
            n_skipped = int((gap - self.spec.approach_gap) // step)
            if n_skipped <= 0:
                break
            self._advance_fingers(n_skipped * step)
        return n_steps

    def _carry(self) -> str:
        """Lift, motion sequence, hold; "failure" if the part slipped out on the way."""
        spec = self.spec
        dt = self.step_time
        lift = speed_profile(
            spec.lift_distance, spec.lift_speed, spec.acceleration, spec.acceleration, dt
        )
        profiles = [("lift", lift)]
        if spec.motion_distance > 0:
            out = speed_profile(
                spec.motion_distance,
                spec.motion_speed,
                spec.acceleration,
                spec.motion_acceleration,
                dt,
            )
            back = speed_profile(
                spec.motion_distance,
                spec.motion_speed,
                spec.motion_acceleration,
                spec.motion_acceleration,
                dt,
            )
            profiles += [("motion", out), ("motion", -back)]
        n_rest = max(1, self._n_steps(spec.rest_time))
        watch = self.watch
        for axis, speeds in profiles:
            cruise_start, cruise_end = cruise_steps(speeds)
            targets = speeds.tolist()  # plain floats: read at every step
            window_poses: list[np.ndarray] = []  # relative poses every rest_time of cruise
            step = 0
            while step < len(targets):
                self._drive_carriage(axis, targets[step])
                self._step()
                if watch is not None:
                    watch(self)
                if self._has_slipped():
                    return "failure"
                is_sample = (
                    spec.skip_cruise
                    and cruise_start <= step < cruise_end
                    and (step - cruise_start) % n_rest == 0
                )
                step += 1
                if is_sample:
                    # The gripper frame is inertial during the cruise: once the part rests
                    # relative to the fingers the rest of the cruise is a hold, and the
                    # measurements are in the TCP frame. Go on braking from cruise speed.
                    # At rest (or jittering in place) the rest of the cruise goes; in a
                    # steady cycle, whole cycles.
                    window_poses.append(self._object_in_tcp())
                    skipped_time = (cruise_end - step) * dt
                    cycle = settled_cycle(window_poses, skipped_time, spec.rest_time)
                    if cycle == 1 or (
                        not cycle and jitters_in_place(window_poses, skipped_time, spec.rest_time)
                    ):
                        step = cruise_end
                    elif cycle:
                        cycle_steps = cycle * n_rest
                        step += (cruise_end - step) // cycle_steps * cycle_steps
            self._drive_carriage(axis, 0.0)
        self._enter("hold")
        n_still = 0
        for _ in range(self._n_steps(spec.hold_time)):
            self._step()
            if watch is not None:
                watch(self)
            if self._has_slipped():
                return "failure"
            n_still = n_still + 1 if self._is_at_rest() else 0
            if n_still >= n_rest:
                break
        return "held"

    def _n_steps(self, duration: float) -> int:
        return max(0, int(round(duration / self.step_time)))

    def _advance(self, duration: float) -> None:
        watch = self.watch
        for _ in range(self._n_steps(duration)):
            self._step()
            if watch is not None:
                watch(self)

    def _enter(self, phase: str) -> None:
        """Start ``phase`` (:data:`PHASES`) and show it to the watcher."""
        self.phase, self.phase_start = phase, self.n_steps
        if self.watch is not None:
            self.watch(self)
