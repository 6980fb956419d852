"""The report's picture of the fingers holding the part: seating, contact, holes, drawing."""

import math

import numpy as np
import pytest
import trimesh
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D

from gripopt.report.grasp_picture import CONTACT_COLOUR, plot_grasp_picture
from gripopt.report.grasp_seating import (
    HoleMark,
    _closest_hit,
    _surface_distances,
    grasp_picture_data,
    seat_offsets,
)
from gripopt.report.plots import figure_png_bytes

MM = 1e-3
HOLE = HoleMark("M5 Ø5.5", (-10 * MM, 0.0, -65 * MM), (1.0, 0.0, 0.0), 5.5 * MM)


def box_finger() -> trimesh.Trimesh:
    """A 20 (x) × 25 (y) × 100 (z) mm finger in the left-finger frame: face x = 0,
    material at x <= 0, z from -75 to 25 mm."""
    finger = trimesh.creation.box(extents=(20 * MM, 25 * MM, 100 * MM))
    finger.apply_translation((-10 * MM, 0.0, -25 * MM))
    return finger


def box_part(centre=(0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    part = trimesh.creation.box(extents=(10 * MM, 10 * MM, 10 * MM))
    part.apply_translation(centre)
    return part


def cylinder_along_y(radius: float, sections: int = 32) -> trimesh.Trimesh:
    part = trimesh.creation.cylinder(radius=radius, height=20 * MM, sections=sections)
    part.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, (1, 0, 0)))
    return part


@pytest.fixture(scope="module")
def boxes():
    return grasp_picture_data(
        box_finger(), box_finger(), box_part(), holes=(HOLE,), title="two boxes"
    )


# --- seating ----------------------------------------------------------------------------


def test_box_fingers_seat_on_the_box_faces(boxes):
    s_left, s_right = seat_offsets(box_finger(), box_finger(), box_part())
    assert s_left == pytest.approx(-5 * MM, abs=1e-9)
    assert s_right == pytest.approx(5 * MM, abs=1e-9)
    assert boxes.offsets == pytest.approx((s_left, s_right), abs=1e-12)
    # seated: touching, not overlapping
    assert boxes.left.bounds[1, 0] == pytest.approx(boxes.part.bounds[0, 0], abs=1e-9)
    assert boxes.right.bounds[0, 0] == pytest.approx(boxes.part.bounds[1, 0], abs=1e-9)


def test_an_off_centre_part_moves_both_seats():
    s_left, s_right = seat_offsets(box_finger(), box_finger(), box_part((3 * MM, 2 * MM, 0)))
    assert (s_left, s_right) == pytest.approx((-2 * MM, 8 * MM), abs=1e-9)


def test_a_cylinder_seats_at_its_radius():
    radius, sections = 6 * MM, 32
    s_left, s_right = seat_offsets(box_finger(), box_finger(), cylinder_along_y(radius))
    faceting = radius * (1 - math.cos(math.pi / sections))
    assert -s_left == pytest.approx(radius, abs=faceting + 1e-9)
    assert s_right == pytest.approx(radius, abs=faceting + 1e-9)
    # never inside the faceted part: the seat is at or outside its outermost vertex
    assert -s_left >= radius - faceting - 1e-12


def test_a_bump_on_the_finger_seats_by_the_rays_from_the_finger():
    # a 4 × 4 mm bump 2 mm proud of the face, inside the part's 10 × 10 mm footprint: no
    # ray from a part vertex meets it, only the rays from the bump's own corners
    bump = trimesh.creation.box(extents=(2 * MM, 4 * MM, 4 * MM))
    bump.apply_translation((1 * MM, 0.0, 0.0))
    finger = trimesh.boolean.union([box_finger(), bump], engine="manifold")
    s_left, s_right = seat_offsets(finger, finger, box_part())
    assert (s_left, s_right) == pytest.approx((-7 * MM, 7 * MM), abs=1e-9)


def test_a_finger_that_misses_the_part_touches_its_bounding_box():
    part = box_part((0.0, 50 * MM, 0.0))  # beside the 25 mm wide fingers
    s_left, s_right = seat_offsets(box_finger(), box_finger(), part)
    assert (s_left, s_right) == pytest.approx((-5 * MM, 5 * MM), abs=1e-12)


def _tilted_sphere() -> trimesh.Trimesh:
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=8 * MM)
    sphere.apply_transform(trimesh.transformations.euler_matrix(0.3, 0.5, 0.7))
    return sphere


def test_the_x_rays_agree_with_trimeshs_ray_caster():
    sphere = _tilted_sphere()
    rng = np.random.default_rng(0)
    origins = np.column_stack([np.full(400, -20 * MM), rng.uniform(-9 * MM, 9 * MM, (400, 2))])
    direction = np.array([1.0, 0.0, 0.0])
    locations, index_ray, _ = trimesh.ray.ray_triangle.RayMeshIntersector(
        sphere
    ).intersects_location(origins, np.tile(direction, (400, 1)))
    expected = np.min(locations[:, 0] - origins[index_ray, 0])
    assert _closest_hit(sphere, origins, direction) == pytest.approx(expected, abs=1e-12)
    # the same from the other side, and a miss
    origins[:, 0] = 20 * MM
    locations, index_ray, _ = trimesh.ray.ray_triangle.RayMeshIntersector(
        sphere
    ).intersects_location(origins, np.tile(-direction, (400, 1)))
    expected = np.min(origins[index_ray, 0] - locations[:, 0])
    assert _closest_hit(sphere, origins, -direction) == pytest.approx(expected, abs=1e-12)
    assert _closest_hit(sphere, origins + (0, 30 * MM, 0), -direction) is None


def test_surface_distances_are_exact_within_the_reach():
    sphere = _tilted_sphere()
    points = np.random.default_rng(1).uniform(-12 * MM, 12 * MM, (300, 3))
    # brute force: every point against every triangle
    pairs = trimesh.triangles.closest_point(
        np.tile(sphere.triangles, (len(points), 1, 1)), np.repeat(points, len(sphere.faces), 0)
    )
    brute = np.linalg.norm(pairs - np.repeat(points, len(sphere.faces), 0), axis=1)
    brute = brute.reshape(len(points), -1).min(axis=1)
    reach = 2 * MM
    found = _surface_distances(sphere, points, reach)
    within = brute <= reach
    assert 20 < within.sum() < len(points)
    np.testing.assert_allclose(found[within], brute[within], atol=1e-12)
    assert np.isinf(found[~within]).all()


# --- contact ----------------------------------------------------------------------------


def test_contact_faces_are_the_inner_faces_against_the_part(boxes):
    distance = boxes.contact_distance
    assert distance == pytest.approx(0.2 * MM)  # 2 % of 10 mm is under the 0.2 mm floor
    for mesh, contact, inward in (
        (boxes.left, boxes.contact_left, 1.0),
        (boxes.right, boxes.contact_right, -1.0),
    ):
        assert contact.shape == (len(mesh.faces),) and contact.dtype == bool
        assert contact.sum() > 50  # the coarse box face was refined where the part sits
        # every contact face is on the inner face, whose normal points at the part
        normals = mesh.face_normals[contact]
        np.testing.assert_allclose(
            normals, np.broadcast_to((inward, 0, 0), normals.shape), atol=1e-9
        )
        centres = mesh.triangles_center
        assert np.all(np.abs(centres[contact, 1:]) <= 5 * MM + distance + 1e-9)
        # and every inner-face face well inside the part's footprint is in contact
        face_x = boxes.offsets[0] if inward > 0 else boxes.offsets[1]
        on_face = np.isclose(centres[:, 0], face_x, atol=1e-9)
        inside = on_face & np.all(np.abs(centres[:, 1:]) < 4.5 * MM, axis=1)
        assert inside.sum() > 50 and contact[inside].all()
        # the base end is far from the part
        assert not contact[centres[:, 2] < -50 * MM].any()
        assert (centres[:, 2] < -50 * MM).any()


def test_a_coarse_finger_left_as_given_has_no_centroid_near_the_part():
    data = grasp_picture_data(box_finger(), box_finger(), box_part(), contact_resolution=math.inf)
    assert len(data.left.faces) == 12  # two triangles a side, centroids far from the part
    assert not data.contact_left.any()


def test_given_offsets_and_contact_distance_are_used():
    # the left finger 0.5 mm clear of the part: in contact only at a larger distance
    offsets = (-5.5 * MM, 5 * MM)
    near = grasp_picture_data(box_finger(), box_finger(), box_part(), offsets=offsets)
    assert near.offsets == offsets
    assert near.left.bounds[1, 0] == pytest.approx(-5.5 * MM)
    assert not near.contact_left.any() and near.contact_right.any()
    wide = grasp_picture_data(
        box_finger(), box_finger(), box_part(), offsets=offsets, contact_distance=0.6 * MM
    )
    centres = wide.left.triangles_center[wide.contact_left]
    assert len(centres) > 50
    np.testing.assert_allclose(centres[:, 0], -5.5 * MM, atol=1e-12)


# --- holes and dimensions ---------------------------------------------------------------


def test_a_hole_is_marked_on_both_fingers(boxes):
    s_left, s_right = boxes.offsets
    assert len(boxes.holes) == 2
    (label_l, centre_l, axis_l, d_l), (label_r, centre_r, axis_r, d_r) = boxes.holes
    assert label_l == label_r == HOLE.label and d_l == d_r == HOLE.diameter
    np.testing.assert_allclose(centre_l, (s_left - 10 * MM, 0, -65 * MM), atol=1e-12)
    np.testing.assert_allclose(axis_l, (1, 0, 0), atol=1e-12)
    np.testing.assert_allclose(centre_r, (s_right + 10 * MM, 0, -65 * MM), atol=1e-12)
    np.testing.assert_allclose(axis_r, (-1, 0, 0), atol=1e-12)


def test_dimensions_are_the_left_fingers_box(boxes):
    assert boxes.dimensions == pytest.approx({"L": 100 * MM, "B": 25 * MM, "H": 20 * MM})


# --- drawing ----------------------------------------------------------------------------


def _texts(figure: Figure) -> list[str]:
    texts = [t.get_text() for t in figure.texts]
    for ax in figure.axes:
        texts += [t.get_text() for t in ax.texts]
    for legend in figure.legends:
        texts += [t.get_text() for t in legend.get_texts()]
    return texts


def test_the_picture_has_two_labelled_views(boxes):
    figure = plot_grasp_picture(boxes)
    assert isinstance(figure, Figure) and len(figure.axes) == 2
    assert any(isinstance(ax, Axes3D) for ax in figure.axes)
    texts = _texts(figure)
    for expected in ("L 100 mm", "B 25 mm", "H 20 mm", HOLE.label, "two boxes"):
        assert expected in texts, expected
    assert any(text.startswith("contact") for text in texts)
    oblique, along_x = figure.axes
    assert (along_x.elev, along_x.azim) == (0.0, 0.0)  # looking along x
    assert oblique.elev > 0  # the contact faces face ±x: seen as well from above
    for ax in figure.axes:
        # equal scale: the box's sides are in proportion to the axis ranges
        spans = np.array([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())])
        np.testing.assert_allclose(
            ax.get_box_aspect() / spans, ax.get_box_aspect()[0] / spans[0], rtol=1e-9
        )
    assert oblique.get_zlim()[0] < -75 and oblique.get_zlim()[1] > 25  # mm: whole fingers
    # along x: the part's neighbourhood, 3 × its 10 mm across (+ 3 % pad), cut to the finger
    assert along_x.get_zlim() == pytest.approx((-15.9, 15.9))
    assert along_x.get_ylim() == pytest.approx((-13.4, 13.4))  # the finger's 12.5 + pad
    # the hole at z = -65 mm is outside it: listed, not ringed
    assert "outside this view: M5 Ø5.5 (y 0, z -65 mm)" in texts
    assert len(along_x.lines) == 0 and len(oblique.lines) > 2
    assert figure_png_bytes(figure, dpi=40).startswith(b"\x89PNG")


def test_every_label_has_its_glyphs_in_the_default_font(boxes):
    from matplotlib import font_manager, ft2font

    font = ft2font.FT2Font(font_manager.findfont("DejaVu Sans"))
    figure = plot_grasp_picture(boxes)
    texts = (
        _texts(figure)
        + [ax.get_title() for ax in figure.axes]
        + [axis.get_label_text() for ax in figure.axes for axis in (ax.xaxis, ax.yaxis, ax.zaxis)]
    )
    assert "Ø" in "".join(texts) and "y, across (mm)" in texts
    missing = {
        c for text in texts for c in text if not c.isspace() and font.get_char_index(ord(c)) == 0
    }
    assert not missing


def test_the_contact_faces_are_drawn_in_the_contact_colour(boxes):
    figure = plot_grasp_picture(boxes)
    figure_png_bytes(figure, dpi=40)
    along_x = figure.axes[1]
    colours = np.concatenate([c.get_facecolor() for c in along_x.collections])
    # shaded, so compare the hue: red over blue with green in between, as orange is
    contact = CONTACT_COLOUR
    ratio = contact[1] / contact[0]
    orange = (colours[:, 0] > colours[:, 2] + 0.2) & np.isclose(
        colours[:, 1] / colours[:, 0], ratio, atol=0.02
    )
    assert orange.sum() >= boxes.contact_left.sum() // 2


def slot_finger() -> trimesh.Trimesh:
    """The box finger with a trapezoidal slot 5.4 mm deep across its inner face (along
    y), its upper wall leaning more: a Ø15 × 3 mm disc (axis z) seats on that wall only."""
    x, z = np.array([1.0, 1.0, -5.4, -5.4]) * MM, np.array([4.0, -5.0, -1.0, 0.3]) * MM
    section = np.column_stack([x, np.zeros(4), z])
    slot = trimesh.convex.convex_hull(
        np.vstack([section + (0, 20 * MM, 0), section - (0, 20 * MM, 0)])
    )
    return trimesh.boolean.difference([box_finger(), slot], engine="manifold")


@pytest.fixture(scope="module")
def slotted():
    disc = trimesh.creation.cylinder(radius=7.5 * MM, height=3 * MM, sections=64)
    return grasp_picture_data(slot_finger(), slot_finger(), disc, holes=(HOLE,))


def _orange(colours):
    """Which RGBA rows are shades of CONTACT_COLOUR: its hue, and light (not a brown)."""
    ratio = CONTACT_COLOUR[1] / CONTACT_COLOUR[0]
    return (
        np.isclose(colours[:, 1] / colours[:, 0], ratio, atol=0.02)
        & (colours[:, 0] > 0.7)
        & (colours[:, 2] < colours[:, 0] - 0.5)
    )


def test_the_contact_on_a_slot_wall_is_drawn_on_top_and_orange(slotted):
    for mesh, contact in (
        (slotted.left, slotted.contact_left),
        (slotted.right, slotted.contact_right),
    ):
        assert contact.sum() > 20
        # on the upper wall, facing down (and out of the slot)
        assert np.all(mesh.face_normals[contact, 2] < -0.3)
    figure = plot_grasp_picture(slotted)
    figure_png_bytes(figure, dpi=40)
    oblique, along_x = figure.axes
    # along x: the contact faces are a collection of their own, drawn after the finger
    # and the see-through part (no depth sort between collections), all of them orange
    assert not along_x.computed_zorder
    collections = sorted(along_x.collections, key=lambda c: c.get_zorder())
    top, below = collections[-1], collections[:-1]
    assert all(c.get_zorder() < top.get_zorder() for c in below)
    colours = top.get_facecolor()
    assert len(colours) > 20 and _orange(colours).all()
    assert not any(_orange(c.get_facecolor()).any() for c in below)
    part_alpha = np.concatenate([c.get_facecolor()[:, 3] for c in below])
    assert part_alpha.min() < 0.5  # the part is drawn see-through
    # oblique: a downward-facing wall is seen from below, where its faces are drawn
    assert oblique.elev < 0
    colours = np.concatenate([c.get_facecolor() for c in oblique.collections])
    assert _orange(colours).sum() > 20


def test_no_holes_no_hole_legend():
    data = grasp_picture_data(box_finger(), box_finger(), cylinder_along_y(5 * MM))
    texts = _texts(plot_grasp_picture(data))
    assert not any("hole" in text for text in texts)
    assert "L 100 mm" in texts
