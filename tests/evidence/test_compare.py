"""Sim-vs-real comparison (cutout paper §4): sweeps, filter, crossings, κ, CSV, plots."""

import math
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from gripopt.common.perturb import AXES, TrialSet
from gripopt.evidence.agreement import agreement, cohens_kappa
from gripopt.evidence.outcomes import OUTCOMES, majority_outcomes, outcome_fractions, sweep_table
from gripopt.evidence.real_trials import (
    RealTrials,
    RealTrialsError,
    read_real_trials,
    real_trials_csv,
)
from gripopt.evidence.success_filter import crossing_50, median_filter, success_probability
from gripopt.evidence.sweep_sets import (
    SweepTrialSet,
    sweep_offsets,
    sweep_trial_set,
    sweep_trial_set_from_offsets,
)
from gripopt.report.sweeps import (
    filtered_comparison_data,
    plot_filtered_comparison,
    plot_raw_comparison,
    plot_sweep,
    raw_comparison_data,
    sweep_plot_data,
)

EXAMPLE = Path(__file__).parents[1] / "data" / "real_trials_example.csv"
MM = 1e-3
DEG = math.pi / 180


# ----------------------------------------------------------------- sweep trial set


def test_sweep_offsets_are_symmetric_multiples_of_the_step():
    np.testing.assert_allclose(sweep_offsets(1e-3, 0.5e-3), [-1e-3, -0.5e-3, 0, 0.5e-3, 1e-3])
    # 3 mm / 0.5 mm is 5.999... in floating point: the end must not be lost
    assert len(sweep_offsets(3e-3, 0.5e-3)) == 13
    # a range off the grid keeps 0 and stops at the last multiple inside
    np.testing.assert_allclose(sweep_offsets(1.2e-3, 0.5e-3), [-1e-3, -0.5e-3, 0, 0.5e-3, 1e-3])
    np.testing.assert_array_equal(sweep_offsets(0.0, 1.0), [0.0])
    with pytest.raises(ValueError, match="'step'"):
        sweep_offsets(1.0, 0.0)


def test_sweep_trial_set_moves_one_axis_at_a_time():
    ranges = {"y": 1e-3, "Rz": 4 * DEG}
    steps = {"y": 0.5e-3, "Rz": 2 * DEG}
    trials = sweep_trial_set(["y", "Rz"], ranges, steps, n_variants=2, seed=7)
    assert isinstance(trials, TrialSet) and isinstance(trials, SweepTrialSet)
    per_variant = 1 + 5 + 5
    assert len(trials) == 2 * per_variant
    np.testing.assert_array_equal(trials.variants, np.repeat([0, 1], per_variant))
    # one reference per variant, first
    np.testing.assert_array_equal(np.flatnonzero(trials.is_reference), [0, per_variant])
    assert np.all(trials.deltas[trials.is_reference] == 0)
    assert np.all(np.count_nonzero(trials.deltas, axis=1) <= 1)
    first = slice(0, per_variant)
    np.testing.assert_array_equal(trials.axis_of_trial[first], [""] + ["y"] * 5 + ["Rz"] * 5)
    y, rz = AXES.index("y"), AXES.index("Rz")
    np.testing.assert_allclose(trials.deltas[1:6, y], np.arange(-2, 3) * 0.5e-3)
    np.testing.assert_allclose(trials.deltas[6:11, rz], np.arange(-2, 3) * 2 * DEG)
    # the stored offset is the delta along the stored axis, for every trial
    for axis, offset, delta in zip(trials.axis_of_trial, trials.offsets, trials.deltas):
        assert (offset == 0) if axis == "" else delta[AXES.index(axis)] == offset
    # variants get the same offsets (common random numbers, docs/concepts.md)
    np.testing.assert_array_equal(trials.deltas[first], trials.deltas[per_variant:])
    np.testing.assert_allclose(trials.bounds, [0, 1e-3, 0, 0, 0, 4 * DEG])
    assert trials.generator == "sweep" and trials.seed == 7


def test_sweep_trial_set_names_missing_and_unknown_axes():
    with pytest.raises(ValueError, match=r"steps\['z'\]"):
        sweep_trial_set(["z"], {"z": 1e-3}, {})
    with pytest.raises(ValueError, match="Got 'w'"):
        sweep_trial_set_from_offsets({"w": [0.0]})


# ----------------------------------------------------------------- outcome table


def test_outcome_fractions_count_interference_as_failure_and_leave_invalid_out():
    axes = ["y"] * 6 + ["Rx"] * 2
    offsets = [0, 0, 0, 0, 1e-3, 1e-3, 0.0, 0.0]
    statuses = ["success", "misaligned", "interference", "invalid"]
    statuses += ["failure", "success", "invalid", "invalid"]
    table = outcome_fractions(axes, offsets, statuses)
    np.testing.assert_array_equal(table.axes, ["y", "y", "Rx"])  # AXES order
    np.testing.assert_allclose(table.offsets, [0, 1e-3, 0])
    np.testing.assert_allclose(table.success[:2], [1 / 3, 1 / 2])
    np.testing.assert_allclose(table.misaligned[:2], [1 / 3, 0])
    np.testing.assert_allclose(table.failure[:2], [1 / 3, 1 / 2])
    np.testing.assert_array_equal(table.n, [3, 2, 0])
    np.testing.assert_array_equal(table.n_invalid, [1, 0, 2])
    assert np.isnan(table.success[2])  # nothing valid at Rx = 0
    np.testing.assert_array_equal(majority_outcomes(table), ["failure", "failure", ""])


def test_offsets_equal_to_a_nanometre_are_one_offset():
    table = outcome_fractions(["y", "y"], [0.5 * MM, 5e-4 + 1e-15], ["success", "failure"])
    assert len(table.offsets) == 1 and table.n[0] == 2


# ----------------------------------------------------------------- filter and crossings


def test_median_filter_takes_the_median_over_the_closed_window():
    offsets = np.arange(7) * 0.5 * MM
    values = np.array([1, 1, 0, 1, 1, 0, 0], float)  # an isolated 0 at 1 mm
    centres, filtered = median_filter(offsets, values, 1 * MM)  # 3-point median
    np.testing.assert_allclose(centres, offsets)
    # ends hold two points (the median of two is their mean); the lone 0 is removed
    np.testing.assert_allclose(filtered, [1, 1, 1, 1, 1, 0, 0])
    # a zero window only pools equal offsets
    _, unfiltered = median_filter(offsets, values, 0.0)
    np.testing.assert_array_equal(unfiltered, values)


def test_median_filter_pools_repeated_offsets_and_sorts():
    centres, filtered = median_filter([2.0, 0.0, 0.0, 0.0], [1.0, 0.0, 1.0, 1.0], 1.0)
    np.testing.assert_array_equal(centres, [0.0, 2.0])
    np.testing.assert_array_equal(filtered, [1.0, 1.0])


def test_success_probability_filters_per_offset_fractions():
    # four trials at 0 (3 successes), one each at ±1: fractions 0, 0.75, 1
    offsets = [-1, 0, 0, 0, 0, 1]
    outcomes = ["failure", "success", "success", "success", "interference", "success"]
    centres, probability = success_probability(offsets, outcomes, window=0.0)
    np.testing.assert_array_equal(centres, [-1, 0, 1])
    np.testing.assert_allclose(probability, [0, 0.75, 1])
    _, smoothed = success_probability(offsets, outcomes, window=2.0)
    np.testing.assert_allclose(smoothed, [0.375, 0.75, 0.875])


def test_crossing_50_interpolates_going_outward_from_zero():
    offsets = np.array([-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0])
    probability = np.array([0.0, 0.2, 0.8, 1.0, 1.0, 0.6, 0.4])
    negative, positive = crossing_50(offsets, probability)
    assert negative == pytest.approx(-1.5)  # 0.8 → 0.2 between -1 and -2
    assert positive == pytest.approx(2.5)  # 0.6 → 0.4 between 2 and 3


def test_crossing_50_takes_the_first_drop_and_nan_when_none():
    # falls below at 1, recovers at 2: the first fall counts; never below on the left
    negative, positive = crossing_50([-1, 0, 1, 2], [1.0, 1.0, 0.0, 1.0])
    assert math.isnan(negative)
    assert positive == pytest.approx(0.5)
    # exactly 0.5 is not below 50 %
    assert math.isnan(crossing_50([0, 1], [1.0, 0.5])[1])
    # failing at the start: both crossings are the start
    assert crossing_50([-1, 0, 1], [1.0, 0.2, 1.0]) == (0.0, 0.0)
    assert all(math.isnan(v) for v in crossing_50([], []))


# ----------------------------------------------------------------- Cohen's kappa


def test_cohens_kappa_matches_the_textbook_two_by_two():
    # Wikipedia "Cohen's kappa": 20 yes/yes, 5 yes/no, 10 no/yes, 15 no/no: p_o 0.7,
    # p_e 0.5, κ = 0.4
    a = ["yes"] * 25 + ["no"] * 25
    b = ["yes"] * 20 + ["no"] * 5 + ["yes"] * 10 + ["no"] * 15
    assert cohens_kappa(a, b, ["yes", "no"]) == pytest.approx(0.4)


def test_cohens_kappa_on_a_hand_computed_three_by_three():
    # confusion (rows a, columns b): [[2, 1, 0], [0, 2, 1], [0, 0, 2]], n = 8
    # p_o = 6/8; marginals a (3, 3, 2), b (2, 3, 3): p_e = (6 + 9 + 6) / 64 = 21/64
    pairs = [("s", "s")] * 2 + [("s", "m")] + [("m", "m")] * 2 + [("m", "f")]
    pairs += [("f", "f")] * 2
    a, b = zip(*pairs)
    expected = (6 / 8 - 21 / 64) / (1 - 21 / 64)
    assert cohens_kappa(a, b, ["s", "m", "f"]) == pytest.approx(expected)


def test_cohens_kappa_degenerate_and_invalid_cases():
    assert cohens_kappa(["success"] * 4, ["success"] * 4, OUTCOMES) == 1.0  # p_e = 1
    assert cohens_kappa(["a", "b"], ["b", "a"], ["a", "b"]) == pytest.approx(-1.0)
    assert math.isnan(cohens_kappa([], [], OUTCOMES))
    with pytest.raises(ValueError, match="'sucess'"):
        cohens_kappa(["sucess"], ["success"], OUTCOMES)


# ----------------------------------------------------------------- real trials CSV


def synthetic_sweep():
    """A simulated sweep of y and Rx with known outcomes (two variants)."""
    trials = sweep_trial_set(
        ["y", "Rx"], {"y": 2 * MM, "Rx": 6 * DEG}, {"y": 0.5 * MM, "Rx": 2 * DEG}, n_variants=2
    )
    statuses = []
    for axis, offset, is_reference in zip(
        trials.axis_of_trial, trials.offsets, trials.is_reference
    ):
        if is_reference:
            statuses.append("success")
        elif axis == "y":
            size = abs(offset) / MM
            statuses.append("success" if size <= 1 else "misaligned" if size < 2 else "failure")
        else:
            statuses.append("interference" if offset < -3 * DEG else "success")
    return trials, statuses


def test_the_example_file_reads_in_si():
    real = read_real_trials(EXAMPLE)
    assert EXAMPLE.read_text().startswith("# EXAMPLE")
    assert isinstance(real, RealTrials) and len(real) == 15
    assert set(real.axes) == {"y", "Rz"}
    np.testing.assert_allclose(real.offsets[:2], [-1 * MM, -1 * MM])
    assert real.offsets[real.axes == "Rz"].max() == pytest.approx(4 * DEG)
    assert real.rotation_error_close[1] == pytest.approx(4.1 * DEG)
    assert math.isnan(real.rotation_error_close[0])
    assert real.lines[0] == 4  # two comment lines and the header come first
    np.testing.assert_allclose(real.offsets_by_axis()["y"], np.arange(-2, 3) * 0.5 * MM)


def test_a_sweep_written_as_real_trials_agrees_perfectly_with_itself(tmp_path):
    trials, statuses = synthetic_sweep()
    simulated = sweep_table(trials, statuses)
    keep = ~trials.is_reference
    path = tmp_path / "trials.csv"
    path.write_text(
        real_trials_csv(trials.axis_of_trial[keep], trials.offsets[keep], np.array(statuses)[keep])
    )
    real = read_real_trials(path)
    result = agreement(real, simulated)
    assert list(result) == ["y", "Rx"]
    for axis, item in result.items():
        assert item.kappa == 1.0, axis
        assert item.majority_agreement == 1.0, axis
        assert len(item.offsets) == (9 if axis == "y" else 7)
        finite = np.isfinite(item.real_crossings)
        np.testing.assert_array_equal(finite, np.isfinite(item.simulated_crossings))
        np.testing.assert_allclose(item.crossing_difference[finite], 0.0, atol=1e-12)
    # y: success within ±1 mm, misaligned beyond; the crossings lie between 1 and 1.5 mm
    assert 1 * MM < result["y"].real_crossings[1] < 1.5 * MM
    assert -1.5 * MM < result["y"].real_crossings[0] < -1 * MM
    # Rx fails only below -3°
    assert -4 * DEG < result["Rx"].real_crossings[0] < -2 * DEG
    assert math.isnan(result["Rx"].real_crossings[1])


def test_agreement_sees_a_disagreeing_simulation():
    real = outcome_fractions(["y"] * 3, [-MM, 0, MM], ["failure", "success", "success"])
    simulated = outcome_fractions(["y"] * 3, [-MM, 0, MM], ["success", "success", "failure"])
    item = agreement(real, simulated, windows={"y": 0.0})["y"]
    assert item.majority_agreement == pytest.approx(1 / 3)
    # confusion [[1, 1], [1, 0]] over (success, failure): p_o 1/3, p_e 5/9
    assert item.kappa == pytest.approx((1 / 3 - 5 / 9) / (1 - 5 / 9))
    np.testing.assert_allclose(item.real_crossings, [-0.5 * MM, math.nan])
    np.testing.assert_allclose(item.simulated_crossings, [math.nan, 0.5 * MM])


HEADER = "axis,offset,unit,outcome\n"


@pytest.mark.parametrize(
    ("rows", "expected"),
    [
        (
            "y,0.5,mm,sucess\n",
            r"line 2, column 'outcome': 'sucess' is not one of success, "
            r"misaligned, failure — did you mean 'success'\?",
        ),
        ("w,0.5,mm,success\n", r"line 2, column 'axis': 'w' is not one of x, y, z, Rx, Ry, Rz"),
        ("y,half,mm,success\n", r"line 2, column 'offset': 'half' is not a finite number"),
        ("y,0.5,,success\n", r"line 2, column 'unit': empty; axis 'y' needs a length unit, "),
        ("Rx,2,mm,success\n", r"line 2, column 'unit': 'mm' is not one of rad, deg, °"),
        ("y,0.5,mm\n", r"line 2: has 3 fields, the header has 4"),
    ],
)
def test_bad_rows_are_named_by_line_and_column(tmp_path, rows, expected):
    path = tmp_path / "trials.csv"
    path.write_text(HEADER + rows)
    with pytest.raises(RealTrialsError, match=f"^{re.escape(str(path))}, {expected}"):
        read_real_trials(path)


def test_a_missing_column_is_named_with_the_required_ones(tmp_path):
    path = tmp_path / "trials.csv"
    path.write_text("# example\naxis,offset,unit\ny,0.5,mm\n")
    with pytest.raises(RealTrialsError, match=r"line 2: missing column 'outcome'; required"):
        read_real_trials(path)


def test_header_units_and_unknown_columns(tmp_path):
    path = tmp_path / "trials.csv"
    path.write_text("axis,offset [mm],unit,outcome,rotation_error_close,outcom\n")
    with pytest.raises(RealTrialsError) as raised:
        read_real_trials(path)
    message = str(raised.value)
    assert "column 'offset [mm]': takes no unit (the unit of each offset goes in" in message
    assert "column 'rotation_error_close': needs an angle unit" in message
    assert "column 'outcom': not a column" in message and "did you mean 'outcome'" in message


def test_every_bad_row_is_reported_at_once(tmp_path):
    path = tmp_path / "trials.csv"
    good = "y,0,mm,success\n"
    bad = [f"y,{i},mm,sucess\n" for i in range(14)]
    path.write_text(HEADER + good + "".join(bad) + "q,1,mm,success\n")
    with pytest.raises(RealTrialsError) as raised:
        read_real_trials(path)
    assert len(raised.value.problems) == 10
    assert raised.value.n_more == 5
    assert raised.value.problems[0].startswith(f"{path}, line 3,")
    assert str(raised.value).endswith("... and 5 more bad rows")


def test_axis_and_outcome_are_read_without_regard_to_case(tmp_path):
    path = tmp_path / "trials.csv"
    path.write_text(HEADER + "RX, 2, deg, Success\n\nrz,0.01,rad,FAILURE\n")
    real = read_real_trials(path)
    np.testing.assert_array_equal(real.axes, ["Rx", "Rz"])
    np.testing.assert_array_equal(real.outcomes, ["success", "failure"])
    np.testing.assert_allclose(real.offsets, [2 * DEG, 0.01])
    np.testing.assert_array_equal(real.lines, [2, 4])


# ----------------------------------------------------------------- plot data and figures


def test_sweep_plot_data_holds_the_drawn_fractions():
    trials, statuses = synthetic_sweep()
    data = sweep_plot_data(sweep_table(trials, statuses))
    assert [panel.axis for panel in data.panels] == ["y", "Rx"]
    y, rx = data.panels
    assert y.unit == "mm" and rx.unit == "deg"
    np.testing.assert_allclose(y.offsets, np.arange(-4, 5) * 0.5)
    np.testing.assert_allclose(rx.offsets, [-6, -4, -2, 0, 2, 4, 6])
    for panel in data.panels:
        np.testing.assert_allclose(panel.success + panel.misaligned + panel.failure, 1.0)
        np.testing.assert_array_equal(panel.n, 2)  # two variants per offset
    np.testing.assert_allclose(y.success, [0, 0, 1, 1, 1, 1, 1, 0, 0])
    np.testing.assert_allclose(y.failure, [1, 0, 0, 0, 0, 0, 0, 0, 1])
    np.testing.assert_allclose(rx.failure, [1, 1, 0, 0, 0, 0, 0])
    assert y.width == pytest.approx(0.4) and rx.width == pytest.approx(1.6)


def test_raw_and_filtered_comparison_data_line_up_the_axes():
    trials, statuses = synthetic_sweep()
    simulated = sweep_table(trials, statuses)
    real = read_real_trials(EXAMPLE).table()
    raw = raw_comparison_data(real, simulated)
    assert [p.axis for p in raw.real.panels] == ["y", "Rx", "Rz"]
    assert [p.axis for p in raw.simulated.panels] == ["y", "Rx", "Rz"]
    assert len(raw.real.panels[1].offsets) == 0  # the real sweep has no Rx
    filtered = filtered_comparison_data(real, simulated)
    y = filtered.panels[0]
    assert y.window == pytest.approx(1.0) and filtered.panels[2].window == pytest.approx(2.0)
    assert np.all((y.real_probability >= 0) & (y.real_probability <= 1))
    # the drawn crossings are those of the filtered curves, in display units
    expected = crossing_50(y.simulated_offsets, y.simulated_probability)
    np.testing.assert_allclose(y.simulated_crossings, expected)
    assert 1.0 < y.simulated_crossings[1] < 1.5


def test_plots_have_one_axes_per_axis():
    trials, statuses = synthetic_sweep()
    simulated = sweep_table(trials, statuses)
    real = read_real_trials(EXAMPLE).table()
    fig = plot_sweep(sweep_plot_data(simulated))
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    gids = [patch.get_gid() for patch in fig.axes[0].patches]
    assert gids == ["success"] * 9 + ["misaligned"] * 9 + ["failure"] * 9  # 3 per y offset
    fig = plot_raw_comparison(raw_comparison_data(real, simulated))
    assert len(fig.axes) == 2 * 3
    fig = plot_filtered_comparison(filtered_comparison_data(real, simulated))
    assert len(fig.axes) == 3
    gids = {line.get_gid() for line in fig.axes[0].lines}
    assert {"real", "simulated", "simulated 50% crossing"} <= gids
    # empty data still gives a figure (nothing to compare is not an error)
    empty = outcome_fractions([], [], [])
    assert isinstance(plot_sweep(sweep_plot_data(empty)), Figure)
