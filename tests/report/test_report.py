"""Tests of gripopt.report: plot data on numbers, figures by their artists, the HTML page."""

import math
import re

import numpy as np
import pytest
from matplotlib import pyplot
from matplotlib.figure import Figure

from gripopt.report import (
    figure_png_bytes,
    history_data,
    plot_history,
    plot_slices,
    render_report,
    save_figure,
    slices_data,
    write_report,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

VARIABLES = [
    {"name": "d", "lower": 0.0, "upper": 0.01, "dimension": "length"},
    {"name": "alpha1", "lower": 0.0, "upper": math.pi, "dimension": "angle"},
]
#: The cutout paper's Tab. 2 weights: S, A, W, T, V weighted; C, R, K not.
WEIGHTS = {"S": 0.1, "C": 0, "A": 1, "W": 0.1, "R": 0, "T": 0.01, "V": 0.01, "K": 0}
WEIGHTED = ("S", "A", "W", "T", "V")


def make_point(index, d, alpha1, objective, stage, slice_variable):
    """A stored point whose indices are simple, distinct functions of f."""
    return {
        "index": index,
        "values": {"d": d, "alpha1": alpha1},
        "objective": objective,
        "indices": {
            "S": objective / 2,
            "C": 0.5,
            "A": objective,
            "W": objective / 3,
            "R": None,  # not computed, as the store keeps it
            "T": 1.0,
            "V": 0.9,
            "K": 0.0,
        },
        "stage": stage,
        "slice_variable": slice_variable,
    }


def two_pass_history():
    """Start, then passes 1 and 2 over d and alpha1, each slice 3 points.

    Pass-2 objectives are offset by 0.5 so the selected slice is recognisable, and the
    pass-2 d slice is stored in descending order to check that x gets sorted.
    """
    points = [make_point(0, 0.005, 1.0, 0.1, "coordinate start", None)]

    def add(values_d, values_alpha1, objectives, stage, variable):
        for d, alpha1, objective in zip(values_d, values_alpha1, objectives):
            points.append(make_point(len(points), d, alpha1, objective, stage, variable))

    add([0.0, 0.005, 0.01], [1.0] * 3, [0.1, 0.2, 0.3], "coordinate pass 1 d", "d")
    add(
        [0.01] * 3,
        [0.0, math.pi / 2, math.pi],
        [0.3, 0.4, 0.2],
        "coordinate pass 1 alpha1",
        "alpha1",
    )
    add([0.01, 0.005, 0.0], [math.pi / 2] * 3, [0.9, 0.7, 0.6], "coordinate pass 2 d", "d")
    add(
        [0.01] * 3,
        [0.0, math.pi / 2, math.pi],
        [0.8, 0.9, 0.75],
        "coordinate pass 2 alpha1",
        "alpha1",
    )
    return points


BEST = {"d": 0.01, "alpha1": math.pi / 2}


def test_slices_data_selects_the_last_slice_in_display_units():
    data = slices_data(two_pass_history(), VARIABLES, WEIGHTS, BEST)

    assert data.index_names == WEIGHTED
    d, alpha1 = data.slices
    assert (d.name, d.unit, d.kind, d.stage) == ("d", "mm", "slice", "coordinate pass 2 d")
    np.testing.assert_allclose(d.x, [0.0, 5.0, 10.0])
    assert tuple(d.series) == (*WEIGHTED, "f")
    np.testing.assert_allclose(d.series["f"], [0.6, 0.7, 0.9])  # sorted with x
    np.testing.assert_allclose(d.series["A"], [0.6, 0.7, 0.9])
    np.testing.assert_allclose(d.series["S"], [0.3, 0.35, 0.45])
    assert d.chosen == pytest.approx(10.0)
    assert (d.lower, d.upper) == pytest.approx((0.0, 10.0))

    assert (alpha1.unit, alpha1.stage) == ("deg", "coordinate pass 2 alpha1")
    np.testing.assert_allclose(alpha1.x, [0.0, 90.0, 180.0])
    np.testing.assert_allclose(alpha1.series["f"], [0.8, 0.9, 0.75])
    assert alpha1.chosen == pytest.approx(90.0)
    assert alpha1.upper == pytest.approx(180.0)


def test_slices_data_keeps_earlier_passes_as_previous_f():
    d, alpha1 = slices_data(two_pass_history(), VARIABLES, WEIGHTS, BEST).slices

    ((x, f),) = d.previous
    np.testing.assert_allclose(x, [0.0, 5.0, 10.0])
    np.testing.assert_allclose(f, [0.1, 0.2, 0.3])
    ((x, f),) = alpha1.previous
    np.testing.assert_allclose(x, [0.0, 90.0, 180.0])
    np.testing.assert_allclose(f, [0.3, 0.4, 0.2])


def test_slices_data_prefers_a_refinement_slice_over_the_passes():
    points = two_pass_history()
    for offset, (d, objective) in enumerate([(0.0075, 0.95), (0.01, 0.9)]):
        points.append(
            make_point(len(points), d, math.pi / 2, objective, "coordinate refine 1 d", "d")
        )
        assert points[-1]["index"] == 13 + offset

    d, _ = slices_data(points, VARIABLES, WEIGHTS, BEST).slices

    assert d.stage == "coordinate refine 1 d"
    np.testing.assert_allclose(d.x, [7.5, 10.0])
    assert len(d.previous) == 2


def test_slices_data_turns_missing_indices_into_nan():
    weights = dict(WEIGHTS, R=0.5)
    d, _ = slices_data(two_pass_history(), VARIABLES, weights, BEST).slices

    assert tuple(d.series) == ("S", "A", "W", "R", "T", "V", "f")
    assert np.isnan(d.series["R"]).all()


def test_slices_data_scatters_f_for_variables_never_sliced():
    objectives = [0.2, 0.5, 0.4, 0.7]
    ds = [0.004, 0.001, 0.009, 0.002]
    points = [
        make_point(i, d, 0.5, objective, "nelder-mead", None)
        for i, (d, objective) in enumerate(zip(ds, objectives))
    ]

    d, alpha1 = slices_data(points, VARIABLES, WEIGHTS, {"d": 0.002}).slices

    assert (d.kind, d.stage, d.previous) == ("scatter", None, ())
    assert tuple(d.series) == ("f",)
    np.testing.assert_allclose(d.x, [1.0, 2.0, 4.0, 9.0])
    np.testing.assert_allclose(d.series["f"], [0.5, 0.7, 0.2, 0.4])
    assert d.chosen == pytest.approx(2.0)
    assert alpha1.chosen is None  # not in the best values: no vertical line


def test_history_data_best_so_far_is_the_prefix_maximum():
    points = two_pass_history()
    data = history_data(points)

    objectives = [point["objective"] for point in points]
    np.testing.assert_array_equal(data.evaluations, np.arange(len(points)))
    np.testing.assert_array_equal(data.objectives, objectives)
    expected = [max(objectives[: i + 1]) for i in range(len(objectives))]
    np.testing.assert_array_equal(data.best_so_far, expected)
    assert np.all(np.diff(data.best_so_far) >= 0)
    assert data.best_position == objectives.index(max(objectives))
    assert data.stages[0] == "coordinate start"


def test_history_data_of_an_empty_history():
    data = history_data([])
    assert data.objectives.shape == data.best_so_far.shape == (0,)
    assert data.best_position is None


def test_plot_slices_draws_one_axes_per_variable_with_the_chosen_line():
    data = slices_data(two_pass_history(), VARIABLES, WEIGHTS, BEST)

    fig = plot_slices(data)

    assert isinstance(fig, Figure)
    assert len(fig.axes) == len(VARIABLES)
    assert len(fig.legends) == 1
    for ax, item in zip(fig.axes, data.slices):
        (chosen,) = [line for line in ax.get_lines() if line.get_gid() == "chosen"]
        np.testing.assert_allclose(chosen.get_xdata(), [item.chosen, item.chosen])
        assert chosen.get_color() == "black"
        f_lines = [
            line
            for line in ax.get_lines()
            if line.get_color() == "black" and line.get_linestyle() == "-" and line is not chosen
        ]
        (f_line,) = f_lines
        np.testing.assert_allclose(f_line.get_xdata(), item.x)
        np.testing.assert_allclose(f_line.get_ydata(), item.series["f"])
        assert f"[{item.unit}]" in ax.get_xlabel()
    assert fig.axes[1].get_xlabel() == "α1 [deg]"


def test_plot_slices_of_a_scatter_and_plot_history_draw():
    points = [make_point(i, 0.001 * i, 0.1 * i, 0.1 * i, "nelder-mead", None) for i in range(5)]
    fig = plot_slices(slices_data(points, VARIABLES, WEIGHTS, points[-1]["values"]))
    assert len(fig.axes) == 2
    assert figure_png_bytes(fig).startswith(PNG_MAGIC)

    ax = plot_history(history_data(points))
    assert ax.get_xlabel() == "evaluation"
    assert figure_png_bytes(ax.figure).startswith(PNG_MAGIC)


def test_save_figure_writes_a_png_atomically_and_closes_the_figure(tmp_path):
    fig = pyplot.figure()
    plot_history(history_data(two_pass_history()), ax=fig.add_subplot())
    path = tmp_path / "plots" / "history.png"

    save_figure(fig, path)

    assert path.read_bytes().startswith(PNG_MAGIC)
    assert [p.name for p in path.parent.iterdir()] == ["history.png"]  # no temp file left
    assert not pyplot.fignum_exists(fig.number)


FULL_REPORT = {
    "title": "magnet <run 1>",
    "summary": [("task", "magnet"), ("part", "<b>magnet</b> & co"), ("seed", 7)],
    "best": [("d", "3.2 mm"), ("α1", "95 deg")],
    "indices": [("A", 0.91234567, 1.0, (0.88, 0.94)), ("R", float("nan"), 0.0, None)],
    "images": [("Slices <Fig. 4>", PNG_MAGIC + b"rest")],
    "history": [
        {"index": 0, "stage": "coordinate start", "f": 0.5, "d": "5 mm"},
        {"index": 1, "stage": "coordinate pass 1 d", "f": 0.6, "d": "0 mm"},
    ],
    "history_columns": ["index", "stage", "d", "f"],
    "files": [("fingers/left.stl", "volume 1.2 cm^3")],
    "reproduce": "gripopt optimize tasks/magnet.yaml --seed 7 > out.txt",
    "notes": ["f < 0.5 means <most> grasps failed."],
}


def test_render_report_is_self_contained():
    page = render_report(FULL_REPORT)

    assert page.startswith("<!DOCTYPE html>")
    for external in ("http://", "https://", "<script", "<link", "@import", "url("):
        assert external not in page
    assert "data:image/png;base64," in page
    (src,) = re.findall(r'src="([^"]*)"', page)
    assert src.startswith("data:image/png;base64,")


def test_render_report_escapes_user_text():
    page = render_report(FULL_REPORT)

    assert "<b>magnet" not in page and "&lt;b&gt;magnet&lt;/b&gt; &amp; co" in page
    assert "<run 1>" not in page and "magnet &lt;run 1&gt;" in page
    assert "<most>" not in page and "f &lt; 0.5" in page
    assert "&lt;Fig. 4&gt;" in page
    assert "&gt; out.txt</code></pre>" in page


def test_render_report_includes_every_section_given():
    page = render_report(FULL_REPORT)

    for heading in (
        "Summary",
        "Chosen design",
        "Quality indices",
        "Figures",
        "History (2 evaluations)",
        "Files",
        "Reproduce",
        "Notes",
    ):
        assert f"<h2>{heading}</h2>" in page
    assert "fingers/left.stl" in page and "volume 1.2 cm^3" in page
    assert "0.912346" in page and "[0.88, 0.94]" in page
    header = re.search(r"<h2>History.*?<thead><tr>(.*?)</tr>", page, re.S).group(1)
    assert re.findall(r"<th>(.*?)</th>", header) == ["index", "stage", "d", "f"]


def test_render_report_leaves_out_sections_not_given():
    page = render_report({"title": "only a title"})
    assert "<h1>only a title</h1>" in page
    assert "<h2>" not in page


def test_render_report_names_an_unknown_key():
    with pytest.raises(ValueError, match="unknown key 'sumary' .* did you mean 'summary'"):
        render_report({"title": "t", "sumary": []})
    with pytest.raises(ValueError, match="'title'"):
        render_report({"summary": []})


def test_write_report_writes_the_rendered_page(tmp_path):
    path = tmp_path / "report.html"
    write_report(FULL_REPORT, path)
    assert path.read_text(encoding="utf-8") == render_report(FULL_REPORT)
    assert [p.name for p in tmp_path.iterdir()] == ["report.html"]
