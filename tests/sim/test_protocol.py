"""The protocol's step settings, on both engines: the rest window (``evaluation.rest_time``),
the carry's step (``evaluation.carry_timestep``) and the skipped free approach
(``evaluation.approach_gap``).

Whether a setting changes the physics is not for these tests: a grasp is chaotic, so a
protocol change is checked statistically over hundreds of trials
(``benchmarks/protocol_check.py``, docs/performance.md). These check that each setting is
a task field that keys the evaluation, reaches the trial and does what it says.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import ENGINES, run_trials
from gripopt.sim.engines import run_trial
from gripopt.sim.protocol import REST_TIME, ProtocolTrial
from gripopt.task import TaskError, load_task
from tests.conftest import ROOT
from tests.sim.test_cruise_skip import _magnet_specs as cruise_scene_specs

TASKS = ROOT / "tasks"
N_TRIALS = 3


def _magnet_specs():
    """The first trials of the cruise tests' magnet in a shallow slot (held, resting
    through the lift)."""
    return cruise_scene_specs()[0][:N_TRIALS]


@pytest.mark.parametrize(
    ("field", "text", "value", "default"),
    [
        ("rest_time", "20 ms", 0.02, REST_TIME),
        ("carry_timestep", "2 ms", 0.002, None),
        ("approach_gap", "0.5 mm", 5.0e-4, 1.0e-3),
    ],
)
def test_a_step_setting_is_a_task_field_in_the_spec_and_the_evaluation_key(
    field, text, value, default
):
    tasks = [
        load_task(TASKS / "magnet.yaml"),
        load_task(TASKS / "magnet.yaml", [f"evaluation.{field}={text}"]),
    ]
    assert [getattr(t.evaluation, field) for t in tasks] == [default, value]
    with Executor(n_jobs=1) as executor:
        evaluators = [Evaluator(task, executor, n_trials=1) for task in tasks]
        assert len({e.key(tasks[0].design) for e in evaluators}) == 2
        assert [getattr(e.specs(tasks[0].design)[0], field) for e in evaluators] == [
            default,
            value,
        ]


@pytest.mark.parametrize("override", ["rest_time=0 ms", "carry_timestep=0 ms", "approach_gap=0 mm"])
def test_a_step_setting_must_be_positive(override):
    with pytest.raises(TaskError, match=rf"evaluation.{override.split('=')[0]}"):
        load_task(TASKS / "magnet.yaml", [f"evaluation.{override}"])


@pytest.mark.parametrize("engine", ENGINES)
def test_a_shorter_rest_window_ends_the_cruise_and_the_hold_sooner(engine):
    """The magnet rests in its fingers through the lift: its cruise is cut short after
    a few sampling windows and the hold ends after one, so windows of 20 ms instead of
    50 ms save steps in every trial, the statuses the same."""
    specs = _magnet_specs()
    default = run_trials(specs, engine)
    short = run_trials([replace(s, rest_time=0.02) for s in specs], engine)
    assert [r.status for r in short] == [r.status for r in default] == ["held"] * N_TRIALS
    assert all(b.n_steps < a.n_steps for a, b in zip(default, short))


@pytest.mark.parametrize("engine", ENGINES)
def test_the_carry_steps_by_its_own_timestep_after_the_close(engine):
    """With a 2 ms carry the close and the settle keep the 1 ms step, so measurement 1 is
    the same bit for bit, and the carry's simulated time is spent in fewer steps."""
    specs = _magnet_specs()
    default = run_trials(specs, engine)
    longer = run_trials([replace(s, carry_timestep=0.002) for s in specs], engine)
    assert [r.status for r in longer] == [r.status for r in default] == ["held"] * N_TRIALS
    for a, b in zip(default, longer):
        assert (b.pose_after_close == a.pose_after_close).all()
        assert b.n_steps < a.n_steps
        assert b.timestep == a.timestep == 1e-3
        # the steps before the carry at 1 ms, the carry's at 2 ms
        assert a.n_steps * 1e-3 == pytest.approx(a.sim_time)
        assert b.sim_time > b.n_steps * 1e-3


def test_a_retry_at_half_the_step_halves_the_carrys_step_too():
    spec = replace(_magnet_specs()[0], carry_timestep=0.004)
    assert ProtocolTrial(spec, 1e-3).carry_timestep == 0.004
    assert ProtocolTrial(spec, 0.5e-3).carry_timestep == 0.002
    assert ProtocolTrial(replace(spec, carry_timestep=None), 0.5e-3).carry_timestep == 0.5e-3


class _Gaps:
    """Records the fingers' gap to the part and whether the part rests, at every step of
    the close."""

    def __init__(self):
        self.gaps: list[float] = []
        self.at_rest: list[bool] = []

    def __call__(self, attempt) -> None:
        if attempt.phase == "close" and attempt.n_steps != attempt.phase_start:
            self.gaps.append(attempt.finger_gap())
            self.at_rest.append(attempt.is_at_rest())


@pytest.mark.parametrize("engine", ENGINES)
def test_the_close_starts_at_the_approach_gap_from_the_part(engine):
    """The magnet floats at rest until the fingers reach it (gravity is off during the
    close), so moving them over their free approach leaves what happens at the contact
    as it was. A finger moved by s comes at most s closer, and the slot's walls meet
    the rim at a slant, so the jump repeats: after the close's first step no finger is
    closer than the approach gap less that step's travel, nor farther than the gap and
    a step. Every trial ends held, in fewer steps than with the whole approach."""
    specs = _magnet_specs()
    gap = specs[0].approach_gap
    assert gap == 1.0e-3  # the default
    whole, jumped = [], []
    for spec in specs:
        whole_gaps, jumped_gaps = _Gaps(), _Gaps()
        whole.append(run_trial(replace(spec, approach_gap=None), engine, whole_gaps))
        jumped.append(run_trial(spec, engine, jumped_gaps))
        step = spec.closing_speed * spec.timestep
        assert gap - step <= jumped_gaps.gaps[0] <= gap + step < 0.5 * whole_gaps.gaps[0]
    assert [r.status for r in jumped] == [r.status for r in whole] == ["held"] * N_TRIALS
    assert sum(r.n_steps for r in jumped) < sum(r.n_steps for r in whole)


@pytest.mark.parametrize("engine", ENGINES)
def test_a_part_set_down_on_its_support_settles_before_the_approach_is_skipped(engine):
    """A box released 1 mm above the table falls and settles while the fingers close:
    the fingers jump only after it has rested for a rest window, and the grasp then
    closes on it where the whole approach does."""
    from tests.sim.test_trial import box_spec

    released = np.array([0.0, 0.0, 0.019, 0.0, 0.0, 0.0, 1.0])  # resting at z = 0.02
    spec = box_spec(10.0, support_z=0.03, object_pose=released, approach_gap=1.0e-3)
    whole_gaps, jumped_gaps = _Gaps(), _Gaps()
    whole = run_trial(replace(spec, approach_gap=None), engine, whole_gaps)
    jumped = run_trial(spec, engine, jumped_gaps)
    step = spec.closing_speed * spec.timestep
    drops = -np.diff(jumped_gaps.gaps)
    jumps = np.flatnonzero(drops > 2 * step)
    assert len(jumps) >= 1
    first = int(jumps[0]) + 1  # the first step after the jump
    n_rest = round(spec.rest_time / spec.timestep)
    assert first > n_rest and all(jumped_gaps.at_rest[first - n_rest : first])
    assert not all(whole_gaps.at_rest[:n_rest])  # it did fall
    assert jumped.status == whole.status == "held"
    assert jumped.n_steps < whole.n_steps
    for result in (whole, jumped):
        assert result.pose_after_close[2] == pytest.approx(0.02, abs=1e-4)


@pytest.mark.parametrize("engine", ENGINES)
def test_fingers_closing_on_nothing_have_no_approach_to_skip(engine):
    """Without a part within the stroke the close runs whole, to the end stop."""
    spec = _magnet_specs()[0]
    far = replace(spec, object_pose=np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0]))
    whole = run_trial(replace(far, approach_gap=None), engine)
    skipped = run_trial(far, engine)
    assert skipped.n_steps == whole.n_steps and skipped.status == whole.status
