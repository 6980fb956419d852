"""The static-friction check behind MuJoCo's stick state, against hand-worked limits."""

from __future__ import annotations

import numpy as np
import pytest

from gripopt.sim.static_friction import can_hold

MU = 0.5
SQUEEZE = 20.0  # N, both fingers together
CLOSING = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])  # left pushes +x, right -x


def flat_faces(half_width: float = 0.01, corner: float = 0.01):
    """A box between flat faces at x = -+half_width: four corner contacts on each."""
    points, normals, fingers = [], [], []
    for finger, x in ((0, -half_width), (1, half_width)):
        for y in (-corner, corner):
            for z in (-corner, corner):
                points.append((x, y, z))
                normals.append((1.0 if finger == 0 else -1.0, 0.0, 0.0))
                fingers.append(finger)
    return np.array(points), np.array(normals), np.array(fingers)


def load(force=(0.0, 0.0, 0.0), torque=(0.0, 0.0, 0.0)) -> np.ndarray:
    return np.array([*force, *torque], dtype=float)


@pytest.mark.parametrize(
    ("direction", "factor", "held"),
    [
        ((0, 0, 1), 0.99, True),
        ((0, 0, 1), 1.01, False),
        ((0, 1, 1), 0.99, True),
        ((0, 1, 1), 1.01, False),
    ],
)
def test_a_box_between_flat_faces_is_held_up_to_mu_times_the_squeeze(direction, factor, held):
    """Any force along the faces up to mu (N_left + N_right): exact along the first edge
    of each cone, which follows the load."""
    unit = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    wrench = load(factor * MU * SQUEEZE * unit)
    assert can_hold(*flat_faces(), CLOSING, MU, 0.0, SQUEEZE, wrench) is held


@pytest.mark.parametrize(("offset", "held"), [(0.9, True), (1.1, False)])
def test_a_tilted_disc_is_held_while_its_couple_is_below_the_friction_couple(offset, held):
    """One rim contact per face, at x = -+r and z = +-c: the normal forces make a
    couple 2·c·N about y, the contacts' friction along z at most 2·mu·N·r: held for
    c < mu·r (a light load, so nearly all friction is free for the couple)."""
    r = 0.0075
    c = offset * MU * r
    points = np.array([(-r, 0.0, c), (r, 0.0, -c)])
    normals = np.array([(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0)])
    held_now = can_hold(
        points, normals, np.array([0, 1]), CLOSING, MU, 0.0, SQUEEZE, load((0.0, 0.0, 1e-6))
    )
    assert held_now is held


@pytest.mark.parametrize(("factor", "held"), [(0.99, True), (1.01, False)])
def test_a_pinched_sphere_resists_a_spin_with_its_torsional_friction(factor, held):
    """Two contacts on the closing axis: a torque about it is held up to 2·mu_t·N."""
    torsional = 2e-4  # m
    points = np.array([(-0.008, 0.0, 0.0), (0.008, 0.0, 0.0)])
    normals = np.array([(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0)])
    spin = factor * torsional * SQUEEZE  # each contact presses SQUEEZE / 2
    assert (
        can_hold(
            points,
            normals,
            np.array([0, 1]),
            CLOSING,
            MU,
            torsional,
            SQUEEZE,
            load(torque=(spin, 0.0, 0.0)),
        )
        is held
    )


def test_a_wedge_steeper_than_friction_is_squeezed_out_unless_the_end_stop_takes_the_grip():
    """Faces leaning by theta with tan(theta) > mu push the part out along z when the
    fingers press; at the end stop the fingers may press less (here not at all)."""
    theta = np.radians(35.0)  # tan 35° = 0.70 > 0.5
    points = np.array([(-0.01, 0.0, 0.0), (0.01, 0.0, 0.0)])
    normals = np.array([(np.cos(theta), 0.0, np.sin(theta)), (-np.cos(theta), 0.0, np.sin(theta))])
    fingers = np.array([0, 1])
    assert not can_hold(points, normals, fingers, CLOSING, MU, 0.0, SQUEEZE, load())
    assert can_hold(points, normals, fingers, CLOSING, MU, 0.0, SQUEEZE, load(), at_end_stop=True)
    gentle = np.radians(20.0)  # tan 20° = 0.36 < 0.5: friction holds the wedge
    normals[:, 0] *= np.cos(gentle) / np.cos(theta)
    normals[:, 2] = np.sin(gentle)
    assert can_hold(points, normals, fingers, CLOSING, MU, 0.0, SQUEEZE, load())


@pytest.mark.parametrize(("factor", "held"), [(0.99, True), (5.0, False)])
def test_no_contact_presses_harder_than_the_whole_grip(factor, held):
    """Walls parallel to the closing direction take no part of the squeeze, so a rigid
    model could press them together without bound and hold any load by their friction;
    each contact is capped at the whole grip force instead. The faces alone hold
    mu·SQUEEZE along y; no more than 4·mu·SQUEEZE can be held by the four contacts."""
    points = np.array([(-0.01, 0.0, 0.0), (0.01, 0.0, 0.0), (0.0, 0.0, 0.01), (0.0, 0.0, -0.01)])
    normals = np.array([(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 0.0, 1.0)])
    fingers = np.array([0, 1, 0, 1])
    wrench = load((0.0, factor * MU * SQUEEZE, 0.0))
    assert can_hold(points, normals, fingers, CLOSING, MU, 0.0, SQUEEZE, wrench) is held


def test_no_contacts_hold_nothing():
    empty = np.zeros((0, 3))
    assert not can_hold(empty, empty, np.zeros(0, dtype=int), CLOSING, MU, 0.0, SQUEEZE, load())
