"""A clamped part stays clamped: the contact model's torsional friction and the static hold.

Point contacts put no limit on a spin about the line through a part's two contacts, so a
pinched disc used to turn by up to 27 deg during a lift. The contact patch's torsional
friction (gripopt.evaluation.contact) resists it, and friction anchors
(``world.set_friction``) stop the creep that Bullet's velocity-only friction leaves (a
disc pushed sideways by the first finger it met used to rock 0.6 mm and 4.7 deg, the disc
in the groove to turn 0.26 deg). These tests gate the simulator on both engines:

- the torsional friction pybullet applies is the contact model's, measured by the torque
  it takes to spin a clamped sphere;
- parts clamped far above their friction limit, in configurations where no couple acts
  or friction holds the couple that does (worked out by hand below), stay put relative
  to the fingers between measurement 1 and measurement 2;
- a part tilted so that a levelling couple acts never turns away from the finger faces.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gripopt.evaluation.contact import contact_model, curvature_radius
from gripopt.sim import Shape, TrialSpec, bodies, run_trial, world
from gripopt.sim._quiet_import import pybullet
from tests.sim.test_trial import FLAT, v_slot

MU = 0.5
GRIP_FORCE = 10.0  # N: at least 17x the friction limit m (g + a) / (2 mu) of every part
FINGER_MODULUS, FINGER_POISSON = 1.7e9, 0.4  # PA12
PART_MODULUS, PART_POISSON = 200e9, 0.3


def disc():
    """The magnet: a 15 x 3 mm disc of 4 g, axis along z_TCP (grasped at its rim)."""
    r, h, m = 0.0075, 0.003, 0.004
    return (
        Shape("cylinder", (r, h)),
        m,
        np.array([m * (3 * r * r + h * h) / 12] * 2 + [m * r * r / 2]),
    )


def cube():
    s, m = 0.02, 0.05
    return Shape("box", (s, s, s)), m, np.full(3, m * 2 * s * s / 12)


def side_cylinder():
    """Ø12 x 30 mm, 20 g, axis across the fingers (y_TCP): grasped on its side."""
    r, length, m = 0.006, 0.03, 0.02
    return (
        Shape("cylinder", (r, length)),
        m,
        np.array([m * (3 * r * r + length**2) / 12] * 2 + [m * r * r / 2]),
    )


def ball():
    r, m = 0.008, 0.02
    return Shape("sphere", (r,)), m, np.full(3, 0.4 * m * r * r)


ACROSS = Rotation.from_euler("x", 90, degrees=True)  # body z -> y_TCP
# The groove of an earlier magnet optimum: 7.5 mm deep, walls 22.5 deg off the face normal.
MAGNET_V = v_slot(0.0075, 0.0075 * np.tan(np.radians(22.5)))
# A 90 deg groove 3 mm deep: the disc's rim edges lock in it near the friction-cone limit
# (before friction anchors the disc offset along it crept 2.4 deg about the closing axis).
SHALLOW_V = v_slot(0.003, 0.003)

SCENES = {
    "disc-flat": (FLAT, disc, Rotation.identity()),
    "disc-V": (MAGNET_V, disc, Rotation.identity()),
    "disc-shallow-V": (SHALLOW_V, disc, Rotation.identity()),
    "cube-flat": (FLAT, cube, Rotation.identity()),
    "side-cylinder-flat": (FLAT, side_cylinder, ACROSS),
    "sphere-flat": (FLAT, ball, Rotation.identity()),
}

# Perturbations in which no couple acts on the clamped part, or friction holds the one
# that does (a turn about the closing axis in a groove, groove_holding_tilt): none,
# offsets along each axis, a turn about the closing axis (position m, rotation deg, TCP
# frame).
NO_COUPLE = {
    "reference": ((0, 0, 0), (0, 0, 0)),
    "x+1mm": ((0.001, 0, 0), (0, 0, 0)),
    "y+1mm": ((0, 0.001, 0), (0, 0, 0)),
    "z+1mm": ((0, 0, 0.001), (0, 0, 0)),
    "Rx+5deg": ((0, 0, 0), (5, 0, 0)),
}


def spec_for(scene: str, position, rotation_deg, force: float = GRIP_FORCE) -> TrialSpec:
    fingers, make_part, base = SCENES[scene]
    shape, mass, inertia = make_part()
    extents = {
        "box": shape.dimensions,
        "cylinder": (2 * shape.dimensions[0],) * 2,
        "sphere": (2 * shape.dimensions[0],) * 3,
    }[shape.kind]
    contact = contact_model(
        MU,
        force,
        None,
        curvature_radius(shape.kind, shape.dimensions, extents),
        FINGER_MODULUS,
        FINGER_POISSON,
        PART_MODULUS,
        PART_POISSON,
    )
    orientation = (Rotation.from_euler("xyz", rotation_deg, degrees=True) * base).as_quat()
    return TrialSpec(
        finger_hulls=fingers,
        object_shape=shape,
        object_mass=mass,
        object_inertia=inertia,
        object_pose=np.array([*position, *orientation]),
        friction=MU,
        support_friction=0.5,
        grip_force=force,
        closing_speed=0.05,
        opening=0.015,
        support_z=None,
        spinning_friction=contact.torsional_friction,
    )


def relative_motion(result) -> tuple[float, float]:
    """Position (m) and angle (deg) the part moved relative to the fingers between the
    two measurements."""
    before, after = result.pose_after_close, result.pose_after_motion
    turn = Rotation.from_quat(after[3:]) * Rotation.from_quat(before[3:]).inv()
    return float(np.linalg.norm(after[:3] - before[:3])), float(np.degrees(turn.magnitude()))


def hold_limits(config: str) -> tuple[float, float]:
    """How far (m) and how much (deg) a clamped part may move relative to the fingers in
    ``config`` (a key of :data:`NO_COUPLE`): the unperturbed grasp is held tighter."""
    return (0.05e-3, 0.2) if config == "reference" else (0.1e-3, 0.5)


def groove_holding_tilt(mu: float, radius: float, thickness: float) -> float:
    """rad, the largest tilt about the closing axis that friction holds for a disc whose
    rim sits in 90 deg grooves (both fingers).

    Tilted by θ about x, the rim touches each groove's two walls at its edges, at
    y = ±(r - h/2)·θ: the walls' normal forces N (45 deg to x and z) make a couple
    2·√2·N·(r - h/2)·θ about x that would level the disc, and the four contacts' friction
    resists that turn with up to 4·μ·N·h/2 (the contacts sit h/2 off the axis and slide
    along y). Friction wins for θ < μ·h / (√2·(r - h/2)).
    """
    return mu * thickness / (math.sqrt(2.0) * (radius - thickness / 2.0))


CASES = [(scene, config) for scene in SCENES for config in NO_COUPLE]
# Every configuration the tests name: the no-couple ones and the held flat tilt.
CONFIGS = {**NO_COUPLE, "Ry+5deg": ((0, 0, 0), (0, 5, 0))}
ENGINE_CASES = [(engine, *case) for engine in ("pybullet", "mujoco") for case in CASES]
# (The disc turned 5 deg in the 90 deg groove stays put between the measurements on both
# engines, from where the close left it: tests/sim/test_close.py checks the close itself.)


def test_the_groove_tilt_of_the_hold_cases_is_held_by_friction():
    shape, _, _ = disc()
    radius, thickness = shape.dimensions
    assert math.degrees(groove_holding_tilt(MU, radius, thickness)) == pytest.approx(10.1, abs=0.1)
    assert NO_COUPLE["Rx+5deg"][1][0] < math.degrees(groove_holding_tilt(MU, radius, thickness))


@pytest.mark.parametrize(
    ("engine", "scene", "config"), ENGINE_CASES, ids=[f"{e}-{s}-{c}" for e, s, c in ENGINE_CASES]
)
def test_a_clamped_part_does_not_move_relative_to_the_fingers(engine, scene, config):
    result = run_trial(spec_for(scene, *NO_COUPLE[config]), engine)
    assert result.status == "held"
    distance, angle = relative_motion(result)
    max_distance, max_angle = hold_limits(config)
    assert distance <= max_distance
    assert angle <= max_angle


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_a_disc_tilted_between_flat_faces_keeps_its_tilt(engine):
    """Tilted about the width axis y, the disc touches each flat face at one rim edge, the
    contacts at most h apart along z: the normal forces make a levelling couple of at most
    N·h, and the two contacts' friction resists the turn with 2·μ·N·r (they sit r off the
    axis and would slide along z). For the magnet disc that is 3 mm·N against 7.5 mm·N:
    friction holds the tilt at any angle, so it must stay through the lift (pybullet
    keeps it to 0.01 deg; MuJoCo levelled it by 1.18 deg through the creep of its soft
    friction until its stick state held the part)."""
    shape, _, _ = disc()
    radius, thickness = shape.dimensions
    assert thickness < 2 * MU * radius  # the couple is below the friction couple
    result = run_trial(spec_for("disc-flat", *CONFIGS["Ry+5deg"]), engine)
    assert result.status == "held"
    distance, angle = relative_motion(result)
    assert distance <= 0.1e-3
    assert angle <= 0.5


def test_without_torsional_friction_the_pinched_disc_spins():
    """The artefact the contact model removes: point contacts let the disc turn freely
    about the closing axis while it is lifted (measured 4.3 deg in the reference)."""
    spec = spec_for("disc-flat", *NO_COUPLE["reference"])
    spun = run_trial(dataclasses.replace(spec, spinning_friction=0.0))
    _, angle = relative_motion(spun)
    assert angle > 1.0
    _, angle_with_patch = relative_motion(run_trial(spec))
    assert angle_with_patch < 0.2


# Tilts that leave a levelling couple at edge contacts (friction may hold it): the part
# must never turn away from the finger faces.
LEVELLING = [
    ("disc-flat", (0, 5, 0)),
    ("cube-flat", (0, 5, 0)),
    ("cube-flat", (0, 0, 5)),
    ("disc-V", (5, 0, 0)),
]


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
@pytest.mark.parametrize(("scene", "tilt"), LEVELLING, ids=[f"{s}-R{t}" for s, t in LEVELLING])
def test_a_tilted_part_never_turns_away_from_the_finger_faces(scene, tilt, engine):
    result = run_trial(spec_for(scene, (0, 0, 0), tilt), engine)
    assert result.status == "held"
    base = SCENES[scene][2]
    axis = np.flatnonzero(tilt)[0]

    def remaining_tilt(pose):
        """deg, what is left of the tilt about its own axis (TCP frame)."""
        turn = Rotation.from_quat(pose[3:]) * base.inv()
        return abs(np.degrees(turn.as_rotvec()[axis]))

    after_close = remaining_tilt(result.pose_after_close)
    after_motion = remaining_tilt(result.pose_after_motion)
    assert after_close <= 5.0 + 0.01  # the close never tilts it further
    assert after_motion <= after_close + 0.02  # nor does the lift


# -- the torsional friction pybullet applies ------------------------------------------------


def spin_of_clamped_sphere(torque: float, spinning_friction: float) -> float:
    """Angle (deg) a sphere clamped between flat fingers at GRIP_FORCE turns about the
    closing axis in 0.2 s under ``torque`` (N m) about that axis; gravity off."""
    shape, mass, inertia = ball()
    with world.connect() as client:
        world.configure_engine(client, 1e-3, 50)
        pose = world.compose(
            world.Pose((0, 0, 0), bodies.TCP_ORIENTATION), world.Pose((0, 0, 0), (0, 0, 0, 1))
        )
        part = bodies.build_object(client, "sphere", shape.dimensions, (), mass, inertia, pose)
        gripper = bodies.build_gripper(client, FLAT, 0.012)
        links = [*gripper.finger_links[0], *gripper.finger_links[1]]
        world.set_friction(client, gripper.body, links, MU)
        world.set_spinning_friction(client, gripper.body, links, spinning_friction)
        world.drive(client, gripper.body, gripper.finger_joints, 0.05, GRIP_FORCE)
        for _ in range(200):  # close and squeeze
            world.step(client)
        start = world.base_pose(client, part).orientation
        for _ in range(200):
            pybullet.applyExternalTorque(
                part, -1, (torque, 0, 0), pybullet.WORLD_FRAME, physicsClientId=client
            )
            world.step(client)
        end = world.base_pose(client, part).orientation
    return float(
        np.degrees((Rotation.from_quat(end) * Rotation.from_quat(start).inv()).magnitude())
    )


def test_pybullet_limits_the_spin_torque_to_the_contact_models():
    """Two point contacts of a sphere, each limited to γ·N about its normal: the sphere
    holds a torque of 0.8 · 2γN and spins under 1.2 · 2γN (γ = 0.1 mm, N = 10 N)."""
    gamma = 1e-4
    limit = 2 * gamma * GRIP_FORCE
    assert spin_of_clamped_sphere(0.8 * limit, gamma) < 0.05
    assert spin_of_clamped_sphere(1.2 * limit, gamma) > 5.0
    assert spin_of_clamped_sphere(0.8 * limit, 0.0) > 5.0
