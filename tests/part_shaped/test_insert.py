"""Part-shaped fingers (SMS paper §3.4) and their validation (docs/concepts.md)."""

from __future__ import annotations

import math
from pathlib import Path

import manifold3d
import numpy as np
import pytest
import trimesh

from gripopt.geometry.mesh import from_manifold, to_manifold
from gripopt.geometry.repair import check_volume
from gripopt.part_shaped.cavity import undercut_free
from gripopt.part_shaped.insert import sms_fingers
from gripopt.part_shaped.nominal_cut import nominal_cut_finger_side, nominal_cut_fingers
from gripopt.part_shaped.sides import ConformalFingers

MM = 1e-3
DEG = math.pi / 180.0
LENGTH, TCP_OFFSET = 0.05, 0.03  # finger spans z in [-30 mm, 20 mm]
Z_RANGE = (-TCP_OFFSET, LENGTH - TCP_OFFSET)
B, T_DEPTH, B_INSERT, H = 12 * MM, 2 * MM, 2 * MM, 6 * MM
THICKNESS = 10 * MM  # nominal_cut blank
RESOLUTION = 0.1 * MM
KEY_DEPTH, KEY_CLEARANCE = 1 * MM, 0.1 * MM
BOX = (30 * MM, 20 * MM, 15 * MM)


def rotation(axis: str, angle: float) -> np.ndarray:
    """Rotation matrix about a coordinate axis."""
    i, j = [(1, 2), (2, 0), (0, 1)]["xyz".index(axis)]
    matrix = np.eye(3)
    matrix[i, i] = matrix[j, j] = math.cos(angle)
    matrix[i, j], matrix[j, i] = -math.sin(angle), math.sin(angle)
    return matrix


def envelope_of(part: trimesh.Trimesh) -> trimesh.Trimesh:
    """Part united with copies moved by y = ±1 mm and turned by ±2° about x, y and z."""
    solid = to_manifold(part)
    transforms = []
    for dy in (-1 * MM, 1 * MM):
        for axis in "xyz":
            for angle in (-2 * DEG, 2 * DEG):
                transforms.append(np.column_stack([rotation(axis, angle), [0.0, dy, 0.0]]))
    copies = [solid] + [solid.transform(matrix) for matrix in transforms]
    union = manifold3d.Manifold.batch_boolean(copies, manifold3d.OpType.Add)
    assert union.status() == manifold3d.Error.NoError
    return from_manifold(union)


def trapezoid() -> trimesh.Trimesh:
    """Asymmetric trapezoidal prism: x–z section from 30 mm (z = -7.5) to 22 mm wide
    (z = +7.5), shifted so the flanks lean differently, 20 mm long along y."""
    section = [(-15, -7.5), (15, -7.5), (12, 7.5), (-10, 7.5)]
    corners = [(x * MM, y * MM, z * MM) for x, z in section for y in (-10, 10)]
    return trimesh.convex.convex_hull(np.array(corners))


def box() -> trimesh.Trimesh:
    return trimesh.creation.box(BOX)


def make_sms(part: trimesh.Trimesh) -> ConformalFingers:
    return sms_fingers(
        part,
        envelope_of(part),
        B=B,
        t=T_DEPTH,
        b=B_INSERT,
        H=H,
        finger_length=LENGTH,
        tcp_offset=TCP_OFFSET,
        print_resolution=RESOLUTION,
        key_depth=KEY_DEPTH,
        key_clearance=KEY_CLEARANCE,
    )


def make_nominal_cut(part: trimesh.Trimesh) -> ConformalFingers:
    return nominal_cut_fingers(
        part, B=B, t=T_DEPTH, thickness=THICKNESS, finger_length=LENGTH, tcp_offset=TCP_OFFSET
    )


@pytest.fixture(scope="module", autouse=True)
def coacd_cache(tmp_path_factory):
    """A fresh CoACD cache for this module, so the tests never read a stale entry."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("GRIPOPT_CACHE", str(tmp_path_factory.mktemp("cache")))
        yield


@pytest.fixture(scope="module")
def fingers(coacd_cache):
    """All designs under test, built once: {name: (part, fingers)}."""
    return {
        "nominal_cut box": (box(), make_nominal_cut(box())),
        "nominal_cut trapezoid": (trapezoid(), make_nominal_cut(trapezoid())),
        "sms box": (box(), make_sms(box())),
        "sms trapezoid": (trapezoid(), make_sms(trapezoid())),
    }


SMS = ["sms box", "sms trapezoid"]
SIDES = ["left", "right"]


def dipped_part(part: trimesh.Trimesh, fingers: ConformalFingers, side: str) -> trimesh.Trimesh:
    """The nominal part in a finger's frame, dipped t deep (where the contact face is)."""
    mesh = part.copy()
    if side == "left":
        mesh.apply_translation([-fingers.contact_offset_left, 0.0, 0.0])
    else:
        # TCP -> right-finger frame: (x, y, z) -> (contact_offset_right - x, -y, z).
        mesh.vertices = mesh.vertices * [-1.0, -1.0, 1.0] + [fingers.contact_offset_right, 0, 0]
    return mesh


def blank_thickness(name: str) -> float:
    return H + T_DEPTH + B_INSERT if name.startswith("sms") else THICKNESS


def cavity_surface_points(base: trimesh.Trimesh, thickness: float, rng) -> np.ndarray:
    """Points of the base's surface not on the blank's outer faces: the cavity surface.

    Faces parallel to x are left out: a ray along x from them grazes their own plane.
    """
    points, faces = trimesh.sample.sample_surface(base, 20000, seed=int(rng.integers(2**31)))
    points = points[np.abs(base.face_normals[faces, 0]) > 1e-6]
    tol = 1e-7
    on_blank = (
        (np.abs(points[:, 0] + thickness) < tol)
        | (np.abs(points[:, 0]) < tol)
        | (np.abs(np.abs(points[:, 1]) - 0.5 * B) < tol)
        | (np.abs(points[:, 2] - Z_RANGE[0]) < tol)
        | (np.abs(points[:, 2] - Z_RANGE[1]) < tol)
    )
    return points[~on_blank]


@pytest.mark.parametrize("name", ["nominal_cut box", "nominal_cut trapezoid", *SMS])
def test_meshes_are_valid_solids(fingers, name):
    _, result = fingers[name]
    meshes = [result.left_base, result.right_base]
    if name.startswith("sms"):
        meshes += [result.left_insert, result.right_insert]
    else:
        assert result.left_insert is None and result.right_insert is None
    for mesh in meshes:
        assert check_volume(mesh) == []
        assert mesh.volume > 0
        # In the left-finger frame: material behind the face plane, inside the blank.
        lower, upper = mesh.bounds
        assert upper[0] <= 1e-9 and lower[0] >= -blank_thickness(name) - 1e-9
        assert np.all(np.abs(mesh.bounds[:, 1]) <= 0.5 * B + 1e-9)


def test_nominal_cut_box_is_a_flat_rectangular_recess(fingers):
    _, result = fingers["nominal_cut box"]
    depth = BOX[2]  # the box's height along z
    blank = B * LENGTH * THICKNESS
    assert result.volume == pytest.approx(blank - B * T_DEPTH * depth, rel=1e-9)
    # Face planes: t inside the box's faces at x = ∓15 mm.
    assert result.face_offset_left == pytest.approx(-0.5 * BOX[0] + T_DEPTH, abs=1e-12)
    assert result.face_offset_right == pytest.approx(0.5 * BOX[0] - T_DEPTH, abs=1e-12)
    for mesh in (result.left_base, result.right_base):
        assert mesh.volume == pytest.approx(result.volume, rel=1e-9)
        # The recess bottom: +x-facing faces on x = -t, together a B × h rectangle.
        normals, centres = mesh.face_normals, mesh.triangles_center
        bottom = (normals[:, 0] > 1 - 1e-9) & (np.abs(centres[:, 0] + T_DEPTH) < 1e-9)
        assert mesh.area_faces[bottom].sum() == pytest.approx(B * depth, rel=1e-9)
        corners = mesh.vertices[np.unique(mesh.faces[bottom])]
        assert corners[:, 2].min() == pytest.approx(-0.5 * depth, abs=1e-12)
        assert corners[:, 2].max() == pytest.approx(0.5 * depth, abs=1e-12)
    assert result.section_thickness.min() == pytest.approx(THICKNESS - T_DEPTH, abs=1e-9)


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("name", ["nominal_cut trapezoid", *SMS])
def test_cavity_is_undercut_free(fingers, name, side):
    _, result = fingers[name]
    base = getattr(result, f"{side}_base")
    points = cavity_surface_points(base, blank_thickness(name), np.random.default_rng(7))
    assert len(points) > 100
    assert undercut_free(base, points, (1.0, 0.0, 0.0))
    # The ray test can fail: the same points leaving backwards cross the base.
    assert not undercut_free(base, points, (-1.0, 0.0, 0.0))


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("name", SMS)
def test_base_and_insert_fill_the_blank_without_overlap(fingers, name, side):
    part, result = fingers[name]
    base = to_manifold(getattr(result, f"{side}_base"))
    insert = to_manifold(getattr(result, f"{side}_insert"))
    assert (base ^ insert).volume() < 1e-15  # m³: 1e-6 mm³
    blank = manifold3d.Manifold.cube((blank_thickness(name), B, LENGTH)).translate(
        (-blank_thickness(name), -0.5 * B, Z_RANGE[0])
    )
    expected = (blank - to_manifold(dipped_part(part, result, side))).volume()
    # Up to the clearance shell around the key: at most its area × the clearance.
    filled = base.volume() + insert.volume()
    assert filled <= expected + 1e-15
    assert filled >= expected - KEY_CLEARANCE * 4 * (B * LENGTH)
    assert result.volume >= filled - 1e-15


def contact_points(insert, base, rng, n=3000):
    """First hits, along -x from outside, that land on the insert below the face plane."""
    yz = rng.uniform([-0.5 * B, Z_RANGE[0]], [0.5 * B, Z_RANGE[1]], size=(n, 2))
    origins = np.column_stack([np.full(n, 0.01), yz])
    directions = np.tile([-1.0, 0.0, 0.0], (n, 1))
    first = {}
    for key, mesh in (("insert", insert), ("base", base)):
        locations, index, _ = mesh.ray.intersects_location(origins, directions, multiple_hits=True)
        x = np.full(n, -np.inf)
        np.maximum.at(x, index, locations[:, 0])
        first[key] = x
    # Margins keep out rays grazing the base–insert interface, where both are hit at once.
    on_insert = (first["insert"] > first["base"] + 1e-6) & (first["insert"] < -1e-6)
    return np.column_stack([first["insert"], yz])[on_insert]


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("name", SMS)
def test_insert_contact_face_is_the_nominal_part_and_at_least_b_thick(fingers, name, side):
    part, result = fingers[name]
    insert, base = getattr(result, f"{side}_insert"), getattr(result, f"{side}_base")
    points = contact_points(insert, base, np.random.default_rng(11))
    assert len(points) > 100
    dipped = dipped_part(part, result, side)
    distance = np.abs(trimesh.proximity.signed_distance(dipped, points))
    assert distance.max() < 0.1 * MM
    # Behind the contact (along -x) the insert is at least b thick.
    origins = points + [-1e-7, 0.0, 0.0]
    locations, index, _ = insert.ray.intersects_location(
        origins, np.tile([-1.0, 0.0, 0.0], (len(points), 1)), multiple_hits=True
    )
    # trimesh also reports the start face (a hit within its tolerance behind the origin).
    ahead = locations[:, 0] < origins[index, 0] - 1e-9
    exit_x = np.full(len(points), -np.inf)
    np.maximum.at(exit_x, index[ahead], locations[ahead, 0])  # nearest exit behind the contact
    thickness = points[:, 0] - exit_x
    assert thickness.min() >= B_INSERT - 1e-6


@pytest.mark.parametrize("name", SMS)
def test_insert_has_a_key_in_a_groove_of_the_base(fingers, name):
    _, result = fingers[name]
    insert = result.left_insert
    # The key reaches key_depth below the deepest cavity floor (x = -t - b).
    assert insert.bounds[0, 0] == pytest.approx(-T_DEPTH - B_INSERT - KEY_DEPTH, abs=1e-9)
    assert result.section_thickness.min() == pytest.approx(H - KEY_DEPTH - KEY_CLEARANCE, abs=1e-9)


def test_right_finger_of_an_asymmetric_part_differs(fingers):
    _, asymmetric = fingers["sms trapezoid"]
    left = to_manifold(asymmetric.left_base)
    right = to_manifold(asymmetric.right_base)
    # More than 1 mm³ of the left finger is not in the right one, and the reverse.
    assert (left - right).volume() > 1e-9 and (right - left).volume() > 1e-9
    assert not all(
        a.shape == b.shape and np.allclose(a, b)
        for a, b in zip(asymmetric.left_pieces, asymmetric.right_pieces)
    )
    # A box is symmetric: the two fingers coincide.
    _, symmetric = fingers["sms box"]
    left = to_manifold(symmetric.left_base)
    right = to_manifold(symmetric.right_base)
    assert (left - right).volume() < 1e-15
    assert symmetric.face_offset_right == pytest.approx(-symmetric.face_offset_left, abs=1e-12)


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("name", ["nominal_cut trapezoid", *SMS])
def test_convex_pieces_are_convex_and_fill_the_finger(fingers, name, side):
    _, result = fingers[name]
    pieces = getattr(result, f"{side}_pieces")
    assert len(pieces) >= 1
    hulls = []
    for piece in pieces:
        assert piece.ndim == 2 and piece.shape[1] == 3
        hull = trimesh.convex.convex_hull(piece)
        # Convex: every vertex lies on its hull.
        distance = np.abs(trimesh.proximity.signed_distance(hull, piece))
        assert distance.max() < 1e-6
        hulls.append(manifold3d.Manifold.hull_points(np.asarray(piece, float)))
    union = manifold3d.Manifold.batch_boolean(hulls, manifold3d.OpType.Add)
    # Exact pieces (geometry.mesh.exact_convex_pieces): disjoint, and their union is the
    # simulated body, base ∪ insert with the key's clearance closed (under 0.1 % here).
    assert sum(h.volume() for h in hulls) == pytest.approx(union.volume(), rel=1e-9)
    body = getattr(result, f"{side}_base").volume
    insert = getattr(result, f"{side}_insert")
    if insert is not None:
        body += insert.volume
    assert union.volume() == pytest.approx(body, rel=2e-3)


def test_parameters_out_of_range_are_rejected():
    part = box()
    with pytest.raises(ValueError, match="'t' parameter of nominal_cut_fingers"):
        nominal_cut_fingers(
            part, B=B, t=0.0, thickness=THICKNESS, finger_length=LENGTH, tcp_offset=TCP_OFFSET
        )
    with pytest.raises(ValueError, match="'key_depth' parameter of sms_fingers"):
        sms_fingers(
            part,
            part,
            B=B,
            t=T_DEPTH,
            b=B_INSERT,
            H=H,
            finger_length=LENGTH,
            tcp_offset=TCP_OFFSET,
            print_resolution=RESOLUTION,
            key_depth=H,
        )
    with pytest.raises(ValueError, match="'side' parameter of nominal_cut_fingers must be"):
        nominal_cut_finger_side(
            part,
            "middle",
            B=B,
            t=T_DEPTH,
            thickness=THICKNESS,
            finger_length=LENGTH,
            tcp_offset=TCP_OFFSET,
        )
    far = part.copy()
    far.apply_translation([0.0, 0.0, 0.1])  # beyond the fingertips
    with pytest.raises(ValueError, match="does not reach into the finger's footprint"):
        nominal_cut_fingers(
            far, B=B, t=T_DEPTH, thickness=THICKNESS, finger_length=LENGTH, tcp_offset=TCP_OFFSET
        )


# -- sms_cutout: the SMS finger with the trapezoidal slot ------------------------------------

SLOT = (1.5 * MM, 2 * MM, 90 * DEG, 90 * DEG)  # d, w, alpha1, alpha2


@pytest.fixture(scope="module")
def slotted(coacd_cache):
    """(part, plain sms fingers, sms fingers with the slot, with a d = 0 slot)."""
    part = trapezoid()
    envelope = envelope_of(part)
    arguments = dict(
        B=B,
        t=T_DEPTH,
        b=B_INSERT,
        H=H,
        finger_length=LENGTH,
        tcp_offset=TCP_OFFSET,
        print_resolution=RESOLUTION,
        key_depth=KEY_DEPTH,
        key_clearance=KEY_CLEARANCE,
    )
    return (
        part,
        sms_fingers(part, envelope, **arguments),
        sms_fingers(part, envelope, slot=SLOT, **arguments),
        sms_fingers(part, envelope, slot=(0.0, *SLOT[1:]), **arguments),
    )


def test_a_slot_of_depth_0_is_the_sms_finger_exactly(slotted):
    _, plain, _, flat_slot = slotted
    for name in ("left_base", "right_base", "left_insert", "right_insert"):
        np.testing.assert_array_equal(
            getattr(flat_slot, name).vertices, getattr(plain, name).vertices
        )
    assert flat_slot.volume == plain.volume
    for a, b in zip(flat_slot.left_pieces, plain.left_pieces, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("side", SIDES)
def test_the_slot_is_cut_from_the_base_face_around_the_cavity(slotted, side):
    _, plain, cut, _ = slotted
    base, plain_base = getattr(cut, f"{side}_base"), getattr(plain, f"{side}_base")
    insert = getattr(cut, f"{side}_insert")
    for mesh in (base, insert):
        assert check_volume(mesh) == []
    # The insert keeps its part-shaped face; the base only loses material ...
    assert insert.volume == pytest.approx(getattr(plain, f"{side}_insert").volume, rel=1e-9)
    removed = to_manifold(plain_base) - to_manifold(base)
    assert (to_manifold(base) - to_manifold(plain_base)).volume() < 1e-15
    assert removed.volume() > 0
    # ... in front of the cavity floor (the slot, and base slivers it cut loose, which
    # the sliver filter drops), as a slot across the whole width.
    low, high = np.array(removed.bounding_box()).reshape(2, 3)
    assert low[0] >= -(T_DEPTH + B_INSERT) - 1e-9 and high[0] <= 1e-9
    deeper = removed ^ manifold3d.Manifold.cube((1.0, 1.0, 1.0)).translate(
        (-1.0 - SLOT[0], -0.5, -0.5)
    )
    assert deeper.volume() < 0.5 * removed.volume()
    assert high[1] - low[1] == pytest.approx(B, abs=1e-9)
    # The cavity with its slot still leaves along the opening direction.
    points = cavity_surface_points(base, blank_thickness("sms"), np.random.default_rng(3))
    assert undercut_free(base, points, (1.0, 0.0, 0.0))
    assert (to_manifold(base) ^ to_manifold(insert)).volume() < 1e-15
    assert cut.section_thickness.min() <= plain.section_thickness.min()


# -- building many designs' fingers on the workers ------------------------------------


def _trapezoid_designs():
    from gripopt.task import load_task

    task = load_task(Path(__file__).parents[2] / "tasks" / "trapezoid_eol.yaml")
    designs = [
        task.design.with_values({"B": B_mm * MM, "t": t_mm * MM})
        for B_mm, t_mm in ((12.727272727272727, 8.272727272727272), (25.0, 5.25))
    ]
    return task, designs


def test_fingers_built_on_the_workers_are_those_built_here():
    from gripopt.evaluation.fingers import FingerBuilder
    from gripopt.evaluation.parallel import Executor

    task, designs = _trapezoid_designs()
    here, there = FingerBuilder(task), FingerBuilder(task)
    with Executor(n_jobs=2) as executor:
        there.build_all(designs, executor)
    assert len(there._geometries) == 2  # built by build_all, not on first use below
    for design in designs:
        a, b = here.geometry(design), there.geometry(design)
        for side in ("left", "right"):
            pieces_a, pieces_b = getattr(a, f"{side}_pieces"), getattr(b, f"{side}_pieces")
            assert len(pieces_a) == len(pieces_b)
            for piece_a, piece_b in zip(pieces_a, pieces_b):
                assert np.array_equal(piece_a, piece_b) and not piece_b.flags.writeable
            for part in ("base", "insert"):
                mesh_a, mesh_b = getattr(a, f"{side}_{part}"), getattr(b, f"{side}_{part}")
                assert np.array_equal(mesh_a.vertices, mesh_b.vertices)
                assert np.array_equal(mesh_a.faces, mesh_b.faces)
        assert np.array_equal(a.section_thickness, b.section_thickness)
        assert not b.section_thickness.flags.writeable
        assert (a.volume, a.face_offset_left, a.contact_offset_right) == (
            b.volume,
            b.face_offset_left,
            b.contact_offset_right,
        )


class _SerialExecutor:
    """An executor stand-in with two "workers" that maps in this process."""

    n_jobs = 2

    in_process = False

    def map(self, chunk_function, items, *, survive=False):
        return chunk_function(list(items))


def test_a_design_that_cannot_be_built_on_a_worker_keeps_its_reason(monkeypatch):
    from gripopt.evaluation import fingers as module
    from gripopt.geometry.mesh import GeometryError

    task, designs = _trapezoid_designs()
    builder = module.FingerBuilder(task)
    recipe = builder._recipe

    def failing_step():
        raise GeometryError("sms (left): blank minus cavity gave no valid solid")

    def one_side_failing(design):
        (left, right), join = recipe(design)
        return ([left, failing_step] if design == designs[1] else [left, right]), join

    monkeypatch.setattr(builder, "_recipe", one_side_failing)
    builder.build_all(designs, _SerialExecutor())
    assert designs[0] in builder._geometries and designs[1] not in builder._geometries
    assert builder.build_problem(designs[0]) is None
    assert builder.build_problem(designs[1]) == (
        "its fingers could not be built: sms (left): blank minus cavity gave no valid solid"
    )
    with pytest.raises(GeometryError, match="blank minus cavity"):
        builder.geometry(designs[1])


# --------------------------------------------------------------------------------------
# The collision model on the record: the exact sweep, its fallbacks, and their names


def _c_shape() -> manifold3d.Manifold:
    """A 'C' along x: a 10 × 8 × 12 mm box (x from -10 mm) with a slot 4 mm high in x cut
    from its +z side, 8 mm deep: the slot's ceiling faces -x above the box's own floor,
    so the lower surface overlaps itself in projection."""
    block = manifold3d.Manifold.cube((10 * MM, 8 * MM, 12 * MM)).translate(
        (-10 * MM, -4 * MM, -6 * MM)
    )
    slot = manifold3d.Manifold.cube((4 * MM, 10 * MM, 9 * MM)).translate(
        (-7 * MM, -5 * MM, -2 * MM)
    )
    return block - slot


def test_prisms_sweep_each_triangle_exactly_to_the_top_plane():
    from gripopt.part_shaped.cavity import _prisms

    rng = np.random.default_rng(3)
    triangles = rng.uniform(-5 * MM, 0.0, size=(6, 3, 3))
    x_top = 1 * MM
    for triangle, prism in zip(triangles, _prisms(triangles, x_top)):
        # A prism under a plane triangle: its projected area times its mean height.
        (y0, z0), (y1, z1), (y2, z2) = triangle[:, 1:]
        area = 0.5 * abs((y1 - y0) * (z2 - z0) - (y2 - y0) * (z1 - z0))
        assert prism.volume() == pytest.approx(area * np.mean(x_top - triangle[:, 0]), rel=1e-9)


def test_a_region_with_an_overhang_is_swept_triangle_by_triangle():
    """The C's lower surface is one patch that overlaps itself in projection, so it is not
    swept as one mesh: its triangles are, and the shadow still spans each column from the
    region's lowest point (the C's floor at x = -10 mm) to the top plane."""
    from gripopt.part_shaped.cavity import _column_solid, shadow

    region, x_top = _c_shape(), 1 * MM
    mesh = from_manifold(region)
    lower = np.flatnonzero(mesh.face_normals[:, 0] <= 1e-9)
    pairs = mesh.face_adjacency[np.all(np.isin(mesh.face_adjacency, lower), axis=1)]
    (patch,) = trimesh.graph.connected_components(pairs, nodes=lower, min_len=1)
    assert _column_solid(mesh, np.asarray(patch), x_top) is None
    swept, triangle_sweep = shadow(region, x_top, "test")
    assert not triangle_sweep  # the patch-by-patch union passed its check
    assert swept.volume() == pytest.approx(11 * MM * 8 * MM * 12 * MM, rel=1e-9)


def test_a_shadow_that_keeps_a_ceiling_is_rebuilt_prism_by_prism(monkeypatch):
    """When the union of the patch solids fails the undercut check (manifold3d left a
    sliver of ceiling where two of them meet: measured on the bevel gear's fingers), the
    shadow is rebuilt from one prism per -x-facing triangle, checked again, and says so."""
    from gripopt.geometry.mesh import GeometryError
    from gripopt.part_shaped import cavity

    region, x_top = to_manifold(trapezoid()), 20 * MM
    exact, fell_back = cavity.shadow(region, x_top, "test")
    assert not fell_back
    check, calls = cavity._check_undercut_free, []

    def first_check_fails(solid, top, step):
        calls.append(step)
        if len(calls) == 1:
            raise GeometryError(f"step '{step}' is not undercut-free: 0.27 mm² (test)")
        return check(solid, top, step)

    monkeypatch.setattr(cavity, "_check_undercut_free", first_check_fails)
    rebuilt, fell_back = cavity.shadow(region, x_top, "test")
    assert fell_back and len(calls) == 2
    assert rebuilt.volume() == pytest.approx(exact.volume(), rel=1e-9)
    assert (rebuilt - exact).volume() == pytest.approx(0.0, abs=1e-15)


def test_fingers_name_their_collision_model(fingers):
    for name, (_, pair) in fingers.items():
        assert pair.collision_model == "exact", name


def test_a_body_over_the_piece_budget_cannot_be_built_and_says_why(monkeypatch):
    from gripopt.geometry.mesh import GeometryError
    from gripopt.part_shaped import sides

    monkeypatch.setattr(sides, "MAX_EXACT_PIECES", 1)
    with pytest.raises(
        GeometryError,
        match="finger body could not be cut into convex pieces: the solid needs more than 1",
    ):
        nominal_cut_finger_side(
            box(),
            "left",
            B=B,
            t=T_DEPTH,
            thickness=THICKNESS,
            finger_length=LENGTH,
            tcp_offset=TCP_OFFSET,
        )


def test_a_pair_takes_the_fallbacks_of_both_sides():
    from gripopt.part_shaped.sides import FingerSide, join_sides

    def side(model):
        return FingerSide(
            base=None,
            insert=None,
            pieces=(),
            volume=1.0,
            face_offset=0.0,
            contact_offset=0.0,
            section_thickness=np.ones(201),
            collision_model=model,
        )

    def joined(left, right):
        return join_sides(
            side(left), side(right), finger_length=LENGTH, tcp_offset=TCP_OFFSET
        ).collision_model

    assert joined("exact", "exact") == "exact"
    assert joined("triangle-sweep", "exact") == "triangle-sweep"
    assert joined("triangle-sweep", "triangle-sweep") == "triangle-sweep"
