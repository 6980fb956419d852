"""The close, checked against Coulomb friction: a disc turned about the closing axis in V
grooves.

The static-hold tests measure from the end of the close. This file checks the close
itself, where the engines differ most (docs/crosscheck.md): how much of a turn about the
closing axis a groove keeps while the fingers close on the part.

The set-up, in the TCP frame: the fingers close along x; each finger's groove runs along
y, symmetric about z = 0, its two walls at the angle ``wall_angle`` to the closing axis
(45 deg: a 90 deg groove; 22.5 deg: the magnet's groove of the static-hold tests). The
magnet disc, its axis along z, is turned by ``turn`` about x. The set-up is symmetric
under a half turn about x and under the mirror x -> -x, so the rim touches all four
walls at once, each at one rim edge, at the disc's support point towards that wall.

- **Rigid contacts.** The disc keeps its turn through the close when friction can hold
  it there (:func:`holds_turn`, a static equilibrium) and no levelling slide is
  consistent with Coulomb friction: while the disc levels, the fingers follow its rim
  down the walls, and with each contact's friction opposing its slip the contact forces'
  couple would have to go on levelling the disc (:func:`levelling_couple`).
- **Elastic contacts.** A wall that sinks into the rim moves along it as well: the
  contact slides down the wall, that slide takes up the contact's friction, and (for
  mu < cot(wall_angle)) the levelling couple wins. Coulomb friction then levels the disc by
  :func:`levelling_per_sink` per metre of sink. Integrated over a depth
  (:func:`turn_after_sink`), that is the least turn a groove keeps when its contacts
  sink that deep; the deepest contact of a trial bounds the sink of its close, so an
  engine that keeps less than this for its own depth has friction weaker than Coulomb's.

The sliding analysis leaves out torsional friction (a couple of at most 0.1 mm per newton
of normal force, against the 0.75 mm of the sliding friction's arm); the static check
includes it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from gripopt.sim import run_trial
from gripopt.sim.static_friction import can_hold
from tests.sim.test_static_hold import GRIP_FORCE, MU, disc, groove_holding_tilt, spec_for

RADIUS, THICKNESS = disc()[0].dimensions
GROOVE_90 = math.radians(45.0)  # tests/sim/test_static_hold.py's shallow groove
MAGNET_GROOVE = math.radians(22.5)  # and its magnet groove
CLOSING = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])  # the left and the right finger


def rim_contacts(
    turn: float, wall_angle: float, radius: float = RADIUS, thickness: float = THICKNESS
):
    """Points (relative to the disc's centre, m), unit normals into the disc and fingers
    (0 left, 1 right) of the four rim-wall contacts, upper wall first on each finger."""
    axis = np.array([0.0, -math.sin(turn), math.cos(turn)])
    points, normals, fingers = [], [], []
    for finger, push in ((0, 1.0), (1, -1.0)):
        for side in (1.0, -1.0):  # the upper wall pushes the rim down, the lower up
            normal = np.array([push * math.sin(wall_angle), 0.0, -side * math.cos(wall_angle)])
            points.append(_support_point(-normal, axis, radius, thickness))
            normals.append(normal)
            fingers.append(finger)
    return np.array(points), np.array(normals), np.array(fingers)


def _support_point(direction, axis, radius, thickness):
    """The point of a disc farthest along ``direction``: on its rim edge."""
    radial = direction - (direction @ axis) * axis
    return (
        radius * radial / np.linalg.norm(radial)
        + 0.5 * thickness * math.copysign(1.0, direction @ axis) * axis
    )


def holds_turn(turn: float, wall_angle: float, mu: float, torsional_friction: float) -> bool:
    """Whether contact forces within friction hold the turned disc still, the fingers
    pressing with their grip force (no load: gravity is off during the close)."""
    points, normals, fingers = rim_contacts(turn, wall_angle)
    return can_hold(
        points, normals, fingers, CLOSING, mu, torsional_friction, 2.0 * GRIP_FORCE, np.zeros(6)
    )


def levelling_couple(
    turn: float, wall_angle: float, mu: float, levelling_rate: float, sink_rate: float
) -> float:
    """The couple (N m per newton of normal force) levelling the disc while it levels at
    ``levelling_rate`` (rad/s) and the walls sink into the rim at ``sink_rate`` (m/s),
    each contact's friction opposing its slip; positive: the slide goes on.

    The disc's centre stays put (symmetry); each finger closes at the speed that keeps
    its contacts on the walls, sinking at ``sink_rate``. All four contacts give the same
    couple, so the upper wall of the right finger stands for them.
    """
    points, normals, _ = rim_contacts(turn, wall_angle)
    point, normal, closing = points[2], normals[2], CLOSING[1]
    level = np.array([-math.copysign(1.0, turn), 0.0, 0.0])  # the levelling direction
    omega = levelling_rate * level
    # The normal part of the rim's velocity relative to the finger is -sink_rate.
    finger_speed = (normal @ np.cross(omega, point) + sink_rate) / (normal @ closing)
    slip = np.cross(omega, point) - finger_speed * closing
    slip -= (slip @ normal) * normal
    force = normal - mu * slip / np.linalg.norm(slip)
    return float(np.cross(point, force) @ level)


def rigid_levelling_limit(wall_angle: float, mu: float) -> float:
    """rad, the turn above which a levelling slide is consistent with rigid contacts
    (``math.pi / 4`` when it is not up to 45 deg)."""

    def slides(turn):
        return levelling_couple(turn, wall_angle, mu, 1.0, 0.0) > 0.0

    if not slides(math.pi / 4):
        return math.pi / 4
    return brentq(
        lambda turn: levelling_couple(turn, wall_angle, mu, 1.0, 0.0), 1e-6, math.pi / 4, xtol=1e-12
    )


def levelling_per_sink(turn: float, wall_angle: float, mu: float) -> float:
    """rad of levelling per metre the walls sink into the rim (Coulomb friction,
    quasi-static); ``inf`` where the disc slides level even on rigid walls."""
    if levelling_couple(turn, wall_angle, mu, 1.0, 0.0) > 0.0:
        return math.inf
    if levelling_couple(turn, wall_angle, mu, 0.0, 1.0) <= 0.0:
        return 0.0  # friction holds the couple while the contacts slide down the walls
    rate = 1.0
    while levelling_couple(turn, wall_angle, mu, rate, 1.0) > 0.0:
        rate *= 2.0
    return brentq(lambda w: levelling_couple(turn, wall_angle, mu, w, 1.0), 0.0, rate, xtol=1e-12)


def turn_after_sink(
    turn: float, sink: float, wall_angle: float, mu: float, n_points: int = 200
) -> float:
    """rad, the turn Coulomb friction keeps while the walls sink ``sink`` (m) into the
    rim, starting from ``turn`` (> 0); a turn above the rigid levelling limit first
    slides down to it.

    The sink it takes to level from ``turn`` down to t is the integral of
    1 / levelling_per_sink from t to ``turn`` (trapezoids on ``n_points`` turns; the
    rate grows without bound towards the rigid limit, where the integrand vanishes).
    """
    turn = min(turn, rigid_levelling_limit(wall_angle, mu))
    if levelling_per_sink(turn, wall_angle, mu) == 0.0:
        # Friction holds the slide down the walls (mu sin(gamma) >= cos(gamma), whatever
        # the turn): no sink levels the disc.
        return turn
    turns = np.linspace(turn, turn / n_points, n_points)
    rates = np.array([levelling_per_sink(t, wall_angle, mu) for t in turns])
    inverse = 1.0 / rates
    needed = np.concatenate(
        [[0.0], np.cumsum(0.5 * (inverse[1:] + inverse[:-1]) * -np.diff(turns))]
    )
    if sink >= needed[-1]:
        return float(turns[-1])
    return float(np.interp(sink, needed, turns))


def turn_after_close(result) -> float:
    """rad, the part's turn about the closing axis (TCP x) after the close."""
    return float(Rotation.from_quat(result.pose_after_close[3:]).as_rotvec()[0])


# -- the analysis against its small-angle closed forms ------------------------------------


def _small_angle_offset(turn, wall_angle):
    """How far along y the rim touches a wall: (r cot(gamma) - h / 2) * turn."""
    return (RADIUS / math.tan(wall_angle) - THICKNESS / 2) * turn


@pytest.mark.parametrize("wall_angle", [GROOVE_90, MAGNET_GROOVE])
def test_the_rim_touches_each_wall_at_an_edge(wall_angle):
    turn = math.radians(0.5)
    points, normals, _ = rim_contacts(turn, wall_angle)
    offset = _small_angle_offset(turn, wall_angle)
    assert np.allclose(np.abs(points[:, 1]), offset, rtol=0.01)
    assert np.allclose(np.abs(points[:, 2]), THICKNESS / 2, rtol=0.01)
    # The normal forces alone make a couple that levels the disc.
    couple = sum(np.cross(p, n) for p, n in zip(points, normals))
    assert couple[0] == pytest.approx(-4 * math.cos(wall_angle) * offset, rel=0.01)


def _small_angle_levelling(turn, wall_angle, mu, rate, sink):
    """:func:`levelling_couple` worked by hand for a small turn: the rim's edge at
    (r, a, h/2) against the wall with normal (-s, 0, -c) slips by
    (c sink + a rate) / s down the wall and h/2 rate along y."""
    s, c = math.sin(wall_angle), math.cos(wall_angle)
    a, half = _small_angle_offset(turn, wall_angle), THICKNESS / 2
    down, along = (c * sink + a * rate) / s, half * rate
    return a * c - mu * (a * s * down + half * along) / math.hypot(down, along)


@pytest.mark.parametrize("wall_angle", [GROOVE_90, MAGNET_GROOVE])
@pytest.mark.parametrize(("rate", "sink"), [(1.0, 0.0), (0.0, 1.0), (300.0, 1.0)])
def test_the_levelling_couple_matches_its_small_angle_form(wall_angle, rate, sink):
    turn = math.radians(0.5)
    exact = levelling_couple(turn, wall_angle, MU, rate, sink)
    assert exact == pytest.approx(
        _small_angle_levelling(turn, wall_angle, MU, rate, sink), rel=0.02, abs=1e-7
    )


def test_a_90_degree_groove_keeps_a_turn_on_rigid_walls():
    """Friction holds the disc at any turn up to 10 deg (the closed form's bound from
    the y friction alone is 10.1 deg; the friction along the walls adds to it), and no
    levelling slide is consistent up to 45 deg: rigid walls would keep the turn."""
    torsion = spec_for("disc-shallow-V", (0, 0, 0), (0, 0, 0)).spinning_friction
    for degrees in (1.0, 5.0, 10.0):
        assert holds_turn(math.radians(degrees), GROOVE_90, MU, torsion)
    assert groove_holding_tilt(MU, RADIUS, THICKNESS) < math.radians(10.2)
    assert rigid_levelling_limit(GROOVE_90, MU) == math.pi / 4


def test_the_magnets_groove_keeps_only_a_small_turn_on_rigid_walls():
    """Walls 22.5 deg off the closing axis press the rim mostly along z, far from the
    axis: a levelling slide is consistent from about 2.3 deg, friction holds no turn
    past about 2.9 deg. The small-angle form puts the slide's onset at the same turn."""
    torsion = spec_for("disc-V", (0, 0, 0), (0, 0, 0)).spinning_friction
    limit = rigid_levelling_limit(MAGNET_GROOVE, MU)
    small_angle = brentq(
        lambda t: _small_angle_levelling(t, MAGNET_GROOVE, MU, 1.0, 0.0), 1e-4, 0.2
    )
    assert limit == pytest.approx(small_angle, rel=0.05)
    assert math.radians(2.0) < limit < math.radians(3.0)
    assert holds_turn(0.99 * limit, MAGNET_GROOVE, MU, torsion)
    assert not holds_turn(math.radians(3.0), MAGNET_GROOVE, MU, torsion)


def test_sinking_walls_level_the_disc_at_a_rate_friction_sets():
    """With μ < cot(γ) the slide down a sinking wall always wins over friction: a 90 deg
    groove turned 5 deg levels about 1.05 deg per 0.1 mm of sink, the magnet's
    groove turned 1 deg about 3.2 deg per 0.1 mm."""
    per_mm = [levelling_per_sink(math.radians(d), GROOVE_90, MU) * 1e-3 for d in (1, 5)]
    assert 0.0 < per_mm[0] < per_mm[1]
    assert math.degrees(per_mm[1] * 0.1) == pytest.approx(1.05, abs=0.1)
    magnet = levelling_per_sink(math.radians(1.0), MAGNET_GROOVE, MU) * 1e-3
    assert math.degrees(magnet * 0.1) == pytest.approx(3.2, abs=0.3)
    assert levelling_per_sink(math.radians(3.0), MAGNET_GROOVE, MU) == math.inf
    kept = turn_after_sink(math.radians(5.0), 0.1e-3, GROOVE_90, MU)
    assert math.radians(3.9) < kept < math.radians(5.0)
    assert turn_after_sink(math.radians(5.0), 0.0, GROOVE_90, MU) == pytest.approx(
        math.radians(5.0)
    )
    # Walls that face the part within the friction angle (gamma >= atan(1 / mu), 63.4
    # deg): friction holds the slide down a sinking wall, and no sink levels the disc.
    facing = math.radians(70.0)
    assert levelling_per_sink(math.radians(5.0), facing, MU) == 0.0
    assert turn_after_sink(math.radians(5.0), 1e-3, facing, MU) == math.radians(5.0)


# -- the engines ----------------------------------------------------------------------------


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
@pytest.mark.parametrize("degrees", [2.5, 5.0])
def test_a_90_degree_groove_keeps_what_coulomb_friction_keeps(engine, degrees):
    """The close may level a turn only as far as Coulomb friction lets the engine's own
    contact depth level it (its deepest finger contact bounds the sink)."""
    result = run_trial(spec_for("disc-shallow-V", (0, 0, 0), (degrees, 0, 0)), engine)
    assert result.status == "held"
    turn = math.radians(degrees)
    floor = turn_after_sink(turn, result.max_penetration, GROOVE_90, MU)
    assert floor <= turn_after_close(result) <= turn + math.radians(0.1)


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_a_turn_friction_cannot_hold_levels_in_the_close(engine):
    """Turned 5 deg in the magnet's groove, past what friction holds there, the disc
    must come out of the close turned less than that."""
    torsion = spec_for("disc-V", (0, 0, 0), (0, 0, 0)).spinning_friction
    assert not holds_turn(math.radians(5.0), MAGNET_GROOVE, MU, torsion)
    result = run_trial(spec_for("disc-V", (0, 0, 0), (5.0, 0, 0)), engine)
    assert result.status == "held"
    assert abs(turn_after_close(result)) < rigid_levelling_limit(MAGNET_GROOVE, MU)
