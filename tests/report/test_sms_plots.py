"""Tests of gripopt.report.sms_plots: the (B, t) feasibility map and the envelope views."""

from __future__ import annotations

from pathlib import Path

import manifold3d
import numpy as np
import pytest
import trimesh
from matplotlib.figure import Figure

from gripopt.geometry.exchange import load_mesh
from gripopt.geometry.mesh import from_manifold
from gripopt.part_shaped.envelope import pose_transforms, sms_envelope, worst_case_mesh
from gripopt.part_shaped.stage1 import SMSError, select_fingers
from gripopt.report.plots import figure_png_bytes
from gripopt.report.sms_plots import (
    REASONS,
    envelope_data,
    feasibility_data,
    plot_envelope,
    plot_feasibility,
)

MESHES = Path(__file__).parents[2] / "tasks" / "meshes"
TRAPEZOIDS = ("trapezoid", "trapezoid_broken_corner", "trapezoid_buildup", "trapezoid_bent_flank")
PAPER_BOUNDS = np.array([0.0, 1e-3, 0.0, *np.radians([2.0, 2.0, 2.0])])
LOOSE = dict(
    mu=0.5,
    p_allow=1e5,
    support_z=None,
    safety_offset=0.002,
    finger_z_range=(-1.0, 1.0),
    alignment_tolerance=0.001,
)
SIZING = dict(E_insert=1e6, insert_thickness=2e-3, E_finger=5e9, finger_length=0.1)
PNG = b"\x89PNG\r\n\x1a\n"


def box(size_mm) -> trimesh.Trimesh:
    return from_manifold(manifold3d.Manifold.cube(tuple(np.asarray(size_mm) * 1e-3), center=True))


@pytest.fixture(scope="module")
def box_selection():
    # 40 × 30 × 20 mm box, Amin = 300 mm²: B = 10 mm (200 mm²) fails on area, the rest
    # is feasible and (20, 1) mm is the most compact. The grid is unsorted on purpose.
    return select_fingers(
        box((40, 30, 20)),
        [0.03, 0.01, 0.02],
        [0.004, 0.001, 0.002],
        F_H=30.0,
        stroke=1.0,
        **LOOSE,
        **SIZING,
    )


@pytest.fixture(scope="module")
def trapezoid_run():
    meshes = [load_mesh(MESHES / f"{name}.stl", 1e-3) for name in TRAPEZOIDS]
    envelope = sms_envelope(worst_case_mesh(meshes), pose_transforms(PAPER_BOUNDS))
    selection = select_fingers(
        envelope,
        np.linspace(0.01, 0.04, 4),
        np.linspace(0.001, 0.008, 8),
        F_H=20.0,
        mu=0.5,
        p_allow=0.1e6,
        stroke=0.07,
        support_z=0.01,
        safety_offset=0.002,
        finger_z_range=(-0.075, 0.025),
        alignment_tolerance=0.002,
        **SIZING,
    )
    return meshes, envelope, selection


# --------------------------------------------------------------------------------------
# Feasibility map


def test_feasibility_data_converts_units_and_sorts_the_axes(box_selection):
    data = feasibility_data(box_selection)
    np.testing.assert_allclose(data.B, [10.0, 20.0, 30.0], rtol=1e-12)
    np.testing.assert_allclose(data.t, [1.0, 2.0, 4.0], rtol=1e-12)
    np.testing.assert_allclose(data.B_edges, [5.0, 15.0, 25.0, 35.0], rtol=1e-12)
    np.testing.assert_allclose(data.t_edges, [0.5, 1.5, 3.0, 5.0], rtol=1e-12)
    # A box face of width B: A = B × 20 mm at every depth.
    np.testing.assert_allclose(data.A, np.repeat([[200.0], [400.0], [600.0]], 3, axis=1))
    assert data.Amin == pytest.approx(300.0, rel=1e-12)
    np.testing.assert_allclose(data.compactness, data.B[:, None] ** 2 + data.t[None, :] ** 2)


def test_feasibility_data_marks_the_chosen_cell(box_selection):
    data = feasibility_data(box_selection)
    assert data.chosen == pytest.approx((20.0, 1.0), rel=1e-12)
    assert data.chosen_index == (1, 0)
    assert data.chosen_A == pytest.approx(box_selection.A * 1e6, rel=1e-12)
    assert data.reason_codes[data.chosen_index] == REASONS.index("feasible")
    assert data.chosen[0] ** 2 + data.chosen[1] ** 2 in data.compactness_levels


def test_reason_codes_match_the_selection_and_counts_sum_to_the_cells(trapezoid_run):
    _, _, selection = trapezoid_run
    grid = selection.grid
    data = feasibility_data(selection)
    for B, t, reason in zip(grid.B, grid.t, grid.reasons):
        i = int(np.argmin(np.abs(data.B - B * 1e3)))
        j = int(np.argmin(np.abs(data.t - t * 1e3)))
        assert REASONS[data.reason_codes[i, j]] == reason
    assert data.counts == selection.counts()
    assert sum(data.counts.values()) == len(grid.reasons) == data.reason_codes.size == 32
    assert data.A.shape == (4, 8)
    i, j = data.chosen_index
    assert (data.B[i], data.t[j]) == pytest.approx((selection.B * 1e3, selection.t * 1e3))
    assert data.A[i, j] == pytest.approx(selection.A * 1e6, rel=1e-12)


def test_feasibility_data_of_an_empty_feasible_set_has_no_chosen_cell():
    with pytest.raises(SMSError) as error:
        select_fingers(
            box((40, 30, 20)),
            [0.01, 0.02],
            [0.001, 0.002],
            F_H=100.0,
            stroke=1.0,
            **LOOSE,
            **SIZING,
        )
    data = feasibility_data(error.value.grid)
    assert data.chosen is None and data.chosen_index is None
    assert data.counts["area"] == 4
    fig = plot_feasibility(data)
    assert not [line for line in fig.axes[0].lines if line.get_gid() == "chosen"]
    assert figure_png_bytes(fig, dpi=50).startswith(PNG)


def test_plot_feasibility_draws_the_star_at_the_chosen_cell(trapezoid_run):
    data = feasibility_data(trapezoid_run[2])
    fig = plot_feasibility(data)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    (star,) = [line for line in ax.lines if line.get_gid() == "chosen"]
    assert star.get_marker() == "*"
    np.testing.assert_allclose(np.column_stack(star.get_data()), [data.chosen], rtol=1e-12)
    # one marker set per reason present, at exactly the cells with that reason
    for code, reason in enumerate(REASONS[1:], start=1):
        marked = [c for c in ax.collections if c.get_gid() == f"reason:{reason}"]
        cells = data.reason_codes == code
        assert len(marked) == int(cells.any())
        if marked:
            B_grid, t_grid = np.meshgrid(data.B, data.t, indexing="ij")
            expected = np.column_stack([B_grid[cells], t_grid[cells]])
            np.testing.assert_allclose(marked[0].get_offsets(), expected)
    assert any(
        line.get_gid() == "compactness" and line.get_linestyle() == "--" for line in ax.lines
    )
    assert "[mm]" in ax.get_xlabel() and "[mm]" in ax.get_ylabel()
    assert ax.get_title()
    assert figure_png_bytes(fig, dpi=60).startswith(PNG)


# --------------------------------------------------------------------------------------
# Envelope


def test_envelope_data_subsamples_and_keeps_the_full_bounds_in_mm(trapezoid_run):
    meshes, envelope, _ = trapezoid_run
    nominal, *variants = meshes
    data = envelope_data(nominal, variants, envelope, max_faces=100)
    assert [item.kind for item in data.meshes] == ["nominal"] + ["variant"] * 3 + ["envelope"]
    for item, mesh in zip(data.meshes, [*meshes, envelope]):
        assert len(item.triangles) <= 100
        assert item.n_faces == len(mesh.faces)
        np.testing.assert_allclose(item.bounds, mesh.bounds * 1e3, rtol=1e-12)
        np.testing.assert_allclose(item.triangles, mesh.triangles[:: item.stride] * 1e3)
    assert data.meshes[-1].stride > 1  # the envelope has more than 100 faces
    all_bounds = np.array([mesh.bounds for mesh in [*meshes, envelope]]) * 1e3
    np.testing.assert_allclose(data.bounds[0], all_bounds[:, 0].min(axis=0))
    np.testing.assert_allclose(data.bounds[1], all_bounds[:, 1].max(axis=0))


def test_envelope_section_of_a_box_is_its_rectangle():
    data = envelope_data(box((40, 30, 20)), [], box((44, 34, 22)), max_faces=4000)
    section = data.meshes[0].section
    assert len(section) > 0
    points = section.reshape(-1, 2)
    np.testing.assert_allclose(points.min(axis=0), [-20.0, -10.0], atol=1e-9)
    np.testing.assert_allclose(points.max(axis=0), [20.0, 10.0], atol=1e-9)
    # the closed outline: total length = the perimeter 2 · (40 + 20) mm
    length = np.linalg.norm(section[:, 1] - section[:, 0], axis=1).sum()
    assert length == pytest.approx(120.0, rel=1e-9)
    # feature edges (the variants' outline): the 12 box edges, 4 × (40 + 30 + 20) mm long
    edges = data.meshes[0].edges
    assert edges.shape == (12, 2, 3)
    assert np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1).sum() == pytest.approx(360.0)


def test_plot_envelope_has_two_views_and_renders(trapezoid_run):
    meshes, envelope, _ = trapezoid_run
    data = envelope_data(meshes[0], meshes[1:], envelope, max_faces=500)
    fig = plot_envelope(data)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 2
    ax3d, ax2d = fig.axes
    assert ax3d.name == "3d"
    assert {c.get_gid() for c in ax3d.collections} == {item.name for item in data.meshes}
    assert {c.get_gid() for c in ax2d.collections} == {item.name for item in data.meshes}
    assert len(fig.legends[0].get_texts()) == len(data.meshes)
    assert figure_png_bytes(fig, dpi=50).startswith(PNG)
