"""Physics validation of the grasp trial (docs/concepts.md, §8): friction limit, self-alignment,
interference, blow-ups, determinism, collision margin, rendering.

The physics checks run on both engines (the ``engine`` fixture); the collision-margin
and rendering checks are pybullet's own."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import multiprocessing

import numpy as np
import pybullet
import pytest
from scipy.optimize import brentq

from gripopt.sim import (
    ENGINES,
    Shape,
    TrialSpec,
    bodies,
    render_trial,
    run_trial,
    run_trials,
    world,
)
from gripopt.sim.protocol import friction_slip

G = 9.81
B = 0.025  # m, finger width
FINGER_BACK, FINGER_BASE, FINGER_TIP = -0.02, -0.075, 0.025  # m, x of the back face, z range
MASS, MU = 0.05, 0.5  # kg, friction finger-object


@pytest.fixture(params=ENGINES)
def engine(request) -> str:
    return request.param


def prism(x: list[float], z: list[float]) -> np.ndarray:
    """(2n, 3) vertices: the x-z polygon (x[i], z[i]) extruded over the finger width."""
    section = np.column_stack([x, z])
    return np.array([[px, y, pz] for px, pz in section for y in (-B / 2, B / 2)])


def block(x0: float, x1: float, z0: float, z1: float) -> np.ndarray:
    return prism([x0, x1, x1, x0], [z0, z0, z1, z1])


FLAT = (block(FINGER_BACK, 0.0, FINGER_BASE, FINGER_TIP),)


def v_slot(depth: float, half_opening: float) -> tuple[np.ndarray, ...]:
    """Symmetric V groove along y centred at z = 0: back slab + two quadrilateral prisms."""
    return (
        block(FINGER_BACK, -depth, FINGER_BASE, FINGER_TIP),
        prism([-depth, 0.0, 0.0, -depth], [FINGER_BASE, FINGER_BASE, -half_opening, 0.0]),
        prism([-depth, 0.0, 0.0, -depth], [0.0, half_opening, FINGER_TIP, FINGER_TIP]),
    )


def rect_slot(depth: float, width: float) -> tuple[np.ndarray, ...]:
    """Rectangular slot along y, ``width`` in z centred at z = 0, ``depth`` into the finger."""
    return (
        block(FINGER_BACK, -depth, FINGER_BASE, FINGER_TIP),
        block(-depth, 0.0, FINGER_BASE, -width / 2),
        block(-depth, 0.0, width / 2, FINGER_TIP),
    )


def box_spec(grip_force: float, **changes) -> TrialSpec:
    """2 cm cube, no support, flat fingers."""
    side = 0.02
    spec = TrialSpec(
        finger_hulls=FLAT,
        object_shape=Shape("box", (side, side, side)),
        object_mass=MASS,
        object_inertia=np.full(3, MASS * 2 * side**2 / 12),
        object_pose=np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
        friction=MU,
        support_friction=0.5,
        grip_force=grip_force,
        closing_speed=0.05,
        opening=0.02,
        support_z=None,
    )
    return dataclasses.replace(spec, **changes)


def cylinder_spec(fingers: tuple[np.ndarray, ...], z_offset: float) -> TrialSpec:
    """Cylinder r = 4 mm, 3 cm long, axis along y_TCP (across the fingers), offset in z."""
    radius, length, mass = 0.004, 0.03, 0.01
    axial = 0.5 * mass * radius**2
    transverse = mass * (3 * radius**2 + length**2) / 12
    s = np.sqrt(0.5)
    return TrialSpec(
        finger_hulls=fingers,
        object_shape=Shape("cylinder", (radius, length)),
        object_mass=mass,
        object_inertia=np.array([transverse, transverse, axial]),
        object_pose=np.array([0.0, 0.0, z_offset, -s, 0.0, 0.0, s]),  # body z -> TCP y
        friction=MU,
        support_friction=0.5,
        grip_force=5.0,
        closing_speed=0.05,
        opening=0.012,
        support_z=None,
    )


def run_trial_on(engine: str, spec: TrialSpec):
    return run_trial(spec, engine)


def assert_identical(a, b) -> None:
    """Every field but wall_time bit-identical."""
    for field in dataclasses.fields(a):
        if field.name == "wall_time":
            continue
        x, y = getattr(a, field.name), getattr(b, field.name)
        assert np.asarray(x).dtype == np.asarray(y).dtype, field.name
        assert np.array_equal(x, y, equal_nan=np.asarray(x).dtype.kind == "f"), field.name


# -- friction limit (docs/concepts.md) -----------------------------------------------------------

FRICTION_LIMIT = MASS * (G + 2.0) / (2 * MU)  # N, m (g + a_lift) / (2 mu), a_lift = 2 m/s^2


def test_box_is_held_above_the_friction_limit(engine):
    result = run_trial_on(engine, box_spec(1.5 * FRICTION_LIMIT))
    assert result.status == "held"
    # Held still: it slides less than 0.5 mm relative to the fingers in the whole carry.
    slip = np.linalg.norm(result.pose_after_motion[:3] - result.pose_after_close[:3])
    assert slip < 5e-4
    # Both fingers touch, and the normal forces add up to the grip force of each finger.
    assert set(result.contact_finger) == {0, 1}
    for finger in (0, 1):
        total = result.contact_forces[result.contact_finger == finger].sum()
        assert total == pytest.approx(1.5 * FRICTION_LIMIT, rel=0.05)
    # Contacts lie on the cube's x faces, normals point into it (object frame).
    assert np.allclose(np.abs(result.contact_points[:, 0]), 0.01, atol=2e-4)
    assert np.all(np.einsum("ij,ij->i", result.contact_normals, -result.contact_points) > 0)
    # Stalled on the cube: inner faces 10 mm from x = 0 (both engines collide exact hulls).
    assert result.finger_opening == pytest.approx(0.01, abs=5e-5)
    assert result.max_penetration < 2e-4


@pytest.mark.parametrize("factor", [0.7, 0.0])
def test_box_is_dropped_below_the_friction_limit(factor, engine):
    result = run_trial_on(engine, box_spec(factor * FRICTION_LIMIT))
    assert result.status == "failure"


def slip_force(spec: TrialSpec) -> float:
    """N, the grip force at which the box slides exactly the drop distance during the
    carry (closed form of the lift ramp, :func:`gripopt.sim.protocol.friction_slip`)."""
    sticking = spec.object_mass * G / (2 * spec.friction)  # below it, it slides forever
    return brentq(
        lambda force: friction_slip(spec, force) - spec.drop_distance,
        sticking * (1 + 1e-9),
        10 * sticking,
        xtol=1e-9,
    )


def test_closed_form_slip_force_lies_between_the_static_limits():
    force = slip_force(box_spec(1.0))
    assert MASS * G / (2 * MU) < force < FRICTION_LIMIT
    assert friction_slip(box_spec(1.0), FRICTION_LIMIT) == 0.0  # ramp carried: no slide


# Both engines drop the box at 0.98x the closed-form force and hold it at 1.02x, the
# friction-limit scan's bracket (python benchmarks/friction_scan.py: pybullet holds it
# from 1.01x since polyhedral contacts, MuJoCo from 1.00x; docs/crosscheck.md).
SLIP_BRACKET = (0.98, 1.02)
# The held box slides at least the closed form's distance on pybullet (8.6 mm against
# 5.8 mm at 1.02x, measured 2026-12-25: its sliding friction is still a little weak). On
# MuJoCo its fingers bounce off the sliding box (a finger off it in 84 of the 431 steps
# after it is gripped at 1.03x) and it slides 5 % short of the closed form (5.52 mm against
# 5.78 mm at 1.02x); before the stick state its creep during settle and hold made up the
# difference (python benchmarks/stick_state.py).
SLIDE_FLOOR = {"pybullet": 1.0, "mujoco": 0.9}


def test_box_slips_the_drop_distance_at_the_closed_form_force(engine):
    force = slip_force(box_spec(1.0))
    below, above = SLIP_BRACKET
    dropped = run_trial_on(engine, box_spec(below * force))
    held = run_trial_on(engine, box_spec(above * force))
    assert dropped.status == "failure"
    assert held.status == "held"
    slide = held.pose_after_motion[2] - held.pose_after_close[2]  # TCP z: towards the tips
    expected = friction_slip(box_spec(1.0), above * force)
    assert SLIDE_FLOOR[engine] * expected < slide < 2 * expected + 1e-3


# -- self-alignment (docs/concepts.md) -----------------------------------------------------------

OFFSET = 0.002  # m, sideways (z) offset of the cylinder


@pytest.mark.parametrize("offset", [OFFSET, -OFFSET])
def test_v_slot_recentres_an_offset_cylinder(offset, engine):
    result = run_trial_on(engine, cylinder_spec(v_slot(depth=0.005, half_opening=0.005), offset))
    assert result.status == "held"
    assert abs(result.pose_after_close[2]) < 5e-4
    # In the 90 deg groove the axis sits r sqrt(2) - d = 0.66 mm proud of the inner face.
    assert result.finger_opening == pytest.approx(0.004 * np.sqrt(2) - 0.005, abs=2e-4)


def test_flat_fingers_leave_the_cylinder_offset(engine):
    result = run_trial_on(engine, cylinder_spec(FLAT, OFFSET))
    assert result.status == "held"
    assert result.pose_after_close[2] == pytest.approx(OFFSET, abs=2e-4)


# -- interference, blow-ups -----------------------------------------------------------------


def test_finger_inside_the_part_is_interference(engine):
    # A 5 cm wide box between fingers opened to +-2 cm: each finger is 5 mm inside it.
    side = 0.05
    spec = box_spec(
        10.0,
        object_shape=Shape("box", (side, 0.02, 0.02)),
        object_inertia=np.full(3, MASS * 2 * side**2 / 12),
    )
    result = run_trial_on(engine, spec)
    assert result.status == "interference"
    assert result.n_steps == 0
    assert np.all(np.isnan(result.pose_after_close))


def test_finger_inside_the_support_is_interference(engine):
    # The cube rests on a support (table) 3 cm behind the TCP; the finger tips reach 2.5 cm.
    on_table = np.array([0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 1.0])
    result = run_trial_on(engine, box_spec(10.0, support_z=0.03, object_pose=on_table))
    assert result.status == "held"
    assert result.pose_after_close[2] == pytest.approx(0.02, abs=1e-4)
    # Table 5 mm nearer: the finger tips are inside it.
    on_table[2] = 0.015
    assert (
        run_trial_on(engine, box_spec(10.0, support_z=0.025 - 0.001, object_pose=on_table)).status
        == "interference"
    )


def test_fingers_closing_on_nothing_stop_at_the_end_stop(engine):
    """The end stop (inner faces at x = 0) is rigid: at 10 N the faces stop on it, not past
    it (MuJoCo's default soft joint limit let them overshoot 3.2 mm here, and 1.1 mm on
    the magnet's 10 mm groove, where they gripped a disc that the groove should cage)."""
    result = run_trial_on(
        engine, box_spec(10.0, object_pose=np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 1.0]))
    )  # the box 10 cm beside the fingers
    assert result.status == "failure"  # nothing held
    assert abs(result.finger_opening) <= 5e-5


def test_touching_fingers_are_not_interference(engine):
    result = run_trial_on(engine, box_spec(1.5 * FRICTION_LIMIT, opening=0.01))
    assert result.status == "held"


@pytest.mark.parametrize(
    "changes",
    [
        {"grip_force": 1e9, "object_mass": 1e-4, "object_inertia": np.full(3, 1e-11)},
        {"timestep": 0.5},
        {"object_pose": np.array([0.0, 0.0, np.nan, 0.0, 0.0, 0.0, 1.0])},
    ],
    ids=["huge-force", "huge-timestep", "nan-pose"],
)
def test_absurd_specs_return_a_status_and_never_raise(changes, engine):
    result = run_trial_on(engine, box_spec(**{"grip_force": 10.0, **changes}))
    assert result.status in {"held", "failure", "interference", "invalid"}
    if result.status == "invalid":
        assert result.timestep == 0.5 * changes.get("timestep", 1e-3)


def test_blown_up_trial_is_invalid_after_the_retry(engine):
    # A cube of 0.1 mg squeezed by 1e9 N: the fingers drive through it.
    result = run_trial_on(engine, box_spec(1e9, object_mass=1e-4, object_inertia=np.full(3, 1e-11)))
    assert result.status == "invalid"
    assert result.timestep == 5e-4


# -- determinism (docs/concepts.md) ----------------------------------------------------------------


def determinism_specs() -> list[TrialSpec]:
    return [
        box_spec(0.7 * FRICTION_LIMIT, object_pose=np.array([0, 0.001, 0.002, 0, 0, 0, 1.0])),
        box_spec(1e9, object_mass=1e-4, object_inertia=np.full(3, 1e-11)),
        cylinder_spec(v_slot(0.005, 0.005), OFFSET),
        box_spec(1.5 * FRICTION_LIMIT, motion_distance=0.02, hold_time=0.05),
    ]


def run_all(specs, engine="pybullet"):
    return [run_trial(spec, engine) for spec in specs]


def test_same_spec_gives_identical_results_in_one_process(engine):
    specs = determinism_specs()
    first = run_all(specs, engine)
    second = run_all(specs[::-1], engine)[::-1]
    for a, b in zip(first, second, strict=True):
        assert_identical(a, b)


def test_reused_connection_gives_identical_results(engine):
    specs = determinism_specs()
    fresh = run_all(specs, engine)
    for a, b in zip(fresh, run_trials(specs, engine), strict=True):
        assert_identical(a, b)


def test_kept_server_outlives_chunks_and_leaves_no_state_behind():
    specs = determinism_specs()
    fresh = run_all(specs)
    client = world.kept_client()
    first_chunk = run_trials(specs[::-1])[::-1]  # another order: other state left behind
    second_chunk = run_trials(specs)
    assert world.kept_client() == client  # the same server for every chunk of this thread
    for a, b, c in zip(fresh, first_chunk, second_chunk, strict=True):
        assert_identical(a, b)
        assert_identical(a, c)
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        assert pool.submit(world.kept_client).result() != client  # one server per thread
    pybullet.disconnect(physicsClientId=client)
    reopened = world.kept_client()
    assert pybullet.isConnected(physicsClientId=reopened)
    assert_identical(fresh[0], run_trials(specs[:1])[0])


def test_same_spec_gives_identical_results_in_another_process(engine):
    specs = determinism_specs()
    here = run_all(specs, engine)
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=context) as pool:
        there = pool.submit(run_all, specs, engine).result()
    for a, b in zip(here, there, strict=True):
        assert_identical(a, b)


# -- exact hulls: no collision margin (gripopt.sim.bodies.HULL_MARGIN) ----------------------------


@pytest.mark.parametrize("kind, dimensions", [("box", (0.02,) * 3), ("sphere", (0.01,))])
def test_known_gap_between_finger_link_and_part_stays_that_gap(kind, dimensions):
    # Measured pitfall: changeDynamics(collisionMargin) is ignored on links; a 2 mm gap
    # to a finger at pybullet's default 1 mm margin reads 1.0 mm. The box is a hull of
    # polyhedral features (clipped against the finger, margins ignored), the sphere a
    # primitive (GJK against the finger's hull, margins counted): both read the true gap.
    gap = 0.002
    with world.connect() as client:
        world.configure_engine(client, 1e-3, 50)
        gripper = bodies.build_gripper(client, FLAT, 0.02)
        # The part's face 2 mm in front of the left inner face at x_tcp = -0.02.
        pose = world.Pose((-0.02 + gap + 0.01, 0.0, 0.0), bodies.TCP_ORIENTATION)
        part = bodies.build_object(client, kind, dimensions, (), 0.05, np.full(3, 1e-6), pose)
        assert world.collision_margin(client, gripper.body, 2) == bodies.HULL_MARGIN == 0.0
        points = world.closest_points(client, gripper.body, part, 0.01)
        left = [p.distance for p in points if p.link_a == 2]
        assert min(left) == pytest.approx(gap, abs=1e-6)


def _sliced(n: int) -> tuple[np.ndarray, ...]:
    """The flat finger cut into ``n`` slabs along z: the same solid in n convex pieces."""
    z = np.linspace(FINGER_BASE, FINGER_TIP, n + 1)
    return tuple(block(FINGER_BACK, 0.0, z0, z1) for z0, z1 in zip(z[:-1], z[1:]))


def test_a_finger_of_more_pieces_than_links_groups_them_into_compound_links():
    """pybullet keeps 127 links per body: a finger of 150 pieces takes its 62 links,
    each a compound of consecutive pieces, and keeps every piece, exact."""
    gap, n = 0.002, 150
    with world.connect() as client:
        world.configure_engine(client, 1e-3, 50)
        gripper = bodies.build_gripper(client, _sliced(n), 0.02)
        left, right = gripper.finger_links
        assert len(left) == len(right) == bodies.MAX_FINGER_LINKS
        assert (
            pybullet.getNumJoints(gripper.body, physicsClientId=client)
            == 2 + 2 * bodies.MAX_FINGER_LINKS
        )
        children = sum(
            len(pybullet.getCollisionShapeData(gripper.body, link, physicsClientId=client))
            for link in left
        )
        assert children == n
        # A 2 cm cube 2 mm in front of the finger's last 30 slabs, up to its tip.
        pose = world.Pose(
            (-0.02 + gap + 0.01, 0.0, -(FINGER_TIP - 0.01)),  # z_tcp = -z
            bodies.TCP_ORIENTATION,
        )
        cube = bodies.build_object(client, "box", (0.02,) * 3, (), 0.05, np.full(3, 1e-6), pose)
        points = [
            p for p in world.closest_points(client, gripper.body, cube, 0.0025) if p.link_a in left
        ]
        nearest = min(p.distance for p in points)
        assert nearest == pytest.approx(gap, abs=1e-6)  # no margin, not pybullet's 1 mm
        facing = {p.link_a for p in points if p.distance < nearest + 1e-6}
        assert left[-1] in facing and left[0] not in facing


def test_a_finger_in_compound_links_holds_a_box_like_the_one_piece_finger():
    one = run_trial(box_spec(5.0), "pybullet")
    many = run_trial(box_spec(5.0, finger_hulls=_sliced(150)), "pybullet")
    assert one.status == many.status == "held"
    assert many.finger_opening == pytest.approx(one.finger_opening, abs=2e-4)


def test_mujoco_insert_stiffness_is_the_static_stiffness_of_each_contact_point():
    """A compliant insert (solref's direct form) yields: the box is held, and the fingers
    stop short by about F / k per contact point (4 points per face: F / (4k)), deeper the
    softer the insert."""
    force = 5.0
    depth = {}
    for stiffness in (2e4, 1e5):
        result = run_trial(box_spec(force, insert_stiffness=stiffness, hold_time=0.1), "mujoco")
        assert result.status == "held"
        depth[stiffness] = 0.01 - result.finger_opening
        assert force / (8 * stiffness) < depth[stiffness] < force / stiffness
    assert depth[2e4] > 3 * depth[1e5]


def test_known_gap_stays_that_gap_in_mujoco():
    """MuJoCo's distance between a finger piece and a box 2 mm in front of it is 2 mm."""
    import mujoco

    from gripopt.sim import mujoco_trial

    gap = 0.002
    spec = box_spec(1.0, object_pose=np.array([-0.02 + gap + 0.01, 0, 0, 0, 0, 0, 1.0]))
    model = mujoco.MjModel.from_xml_string(mujoco_trial.model_xml(spec, 1e-3))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    left = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "left_0")
    cube = next(
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object")
    )
    distance = mujoco.mj_geomDistance(model, data, left, cube, 0.01, np.zeros(6))
    assert distance == pytest.approx(gap, abs=1e-6)


def test_slot_keeps_its_depth_when_closing_on_a_narrow_box(engine, monkeypatch):
    # A 6 mm tall box in a 10 mm wide, 2 mm deep slot: 2 mm gaps to either slot wall, it
    # bottoms in the slot. At pybullet's default 1 mm margin (GJK's contacts) the slot
    # bottom rose by 1 mm; the box and the slot are clipped as polyhedra, exactly.
    spec = box_spec(
        5.0,
        finger_hulls=rect_slot(0.002, 0.010),
        object_shape=Shape("box", (0.016, 0.02, 0.006)),
        hold_time=0.05,
        object_inertia=np.full(3, MASS * 2 * 0.016**2 / 12),
    )
    result = run_trial_on(engine, spec)
    assert result.status == "held"
    assert result.finger_opening == pytest.approx(0.008 - 0.002, abs=5e-5)
    assert abs(result.pose_after_close[2]) < 1e-4  # centred in z: touches no slot wall
    if engine == "pybullet":  # clipping ignores a margin: 1 mm would not fill the slot
        monkeypatch.setattr(bodies, "HULL_MARGIN", 1e-3)
        inflated = run_trial_on(engine, spec)
        assert inflated.finger_opening == pytest.approx(0.008 - 0.002, abs=5e-5)


# -- rendering ---------------------------------------------------------------------------------


def test_render_returns_two_views_side_by_side():
    frames = render_trial(box_spec(1.5 * FRICTION_LIMIT, hold_time=0.05), n_frames=4, size=(64, 48))
    assert len(frames) == 4  # spread over the trial's own steps, however short
    for frame in frames:
        assert frame.shape == (48, 128, 3)
        assert frame.dtype == np.uint8
    assert len(np.unique(frames[0].reshape(-1, 3), axis=0)) > 3  # not all one colour


def test_render_shows_an_interfering_start():
    side = 0.05
    spec = box_spec(10.0, object_shape=Shape("box", (side, 0.02, 0.02)))
    frames = render_trial(spec, n_frames=4, size=(32, 24))
    assert len(frames) == 1


def test_right_finger_may_differ_from_the_left(engine):
    """Part-shaped fingers of an asymmetric part have their own right finger: a right
    face recessed by 2 mm leaves the box 1 mm right of the TCP (the gear keeps the two
    joints symmetric), while identical fingers centre it."""
    recessed = (block(FINGER_BACK, -0.002, FINGER_BASE, FINGER_TIP),)
    symmetric = run_trial_on(engine, box_spec(2 * FRICTION_LIMIT))
    shifted = run_trial_on(engine, box_spec(2 * FRICTION_LIMIT, right_finger_hulls=recessed))
    assert symmetric.status == shifted.status == "held"
    assert abs(symmetric.pose_after_close[0]) < 2e-4
    assert shifted.pose_after_close[0] == pytest.approx(0.001, abs=3e-4)


def test_a_finger_piece_volume_is_its_hull_volume_and_computed_once():
    from scipy.spatial import ConvexHull

    from gripopt.sim.protocol import _cached_piece_volume, piece_volume

    piece = np.array([[0, 0, 0], [0.01, 0, 0], [0, 0.02, 0], [0, 0, 0.03], [0.004, 0.004, 0.004]])
    expected = ConvexHull(piece).volume
    assert piece_volume(piece) == pytest.approx(1e-6, rel=1e-12) == expected
    hits = _cached_piece_volume.cache_info().hits
    assert piece_volume(piece.copy()) == expected  # the same vertices: from the cache
    assert _cached_piece_volume.cache_info().hits == hits + 1
    assert piece_volume(piece * [1, 1, 0]) == 0.0  # flat: no volume, no error
