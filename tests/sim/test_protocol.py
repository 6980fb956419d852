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
        ("approach_gap", "1 mm", 0.001, None),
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
    """Records the fingers' gap to the part after the close's first step."""

    def __init__(self):
        self.after_first_step: list[float] = []

    def __call__(self, attempt) -> None:
        if attempt.phase == "close" and attempt.n_steps == attempt.phase_start + 1:
            self.after_first_step.append(attempt.finger_gap())


@pytest.mark.parametrize("engine", ENGINES)
def test_the_close_starts_at_the_approach_gap_from_the_part(engine):
    """The magnet floats at rest until the fingers reach it (gravity is off during the
    close), so moving them over their free approach leaves what happens at the contact
    as it was. The move is along the closing direction and the nearest points need not
    face each other, so the gap shrinks by at most the move: after it no finger is
    closer than the approach gap (less the first step's travel), and most of the
    approach is gone. Every trial ends held, in fewer steps."""
    specs = _magnet_specs()
    gap = 1.0e-3
    default, jumped = [], []
    for spec in specs:
        whole, skipped = _Gaps(), _Gaps()
        default.append(run_trial(spec, engine, whole))
        jumped.append(run_trial(replace(spec, approach_gap=gap), engine, skipped))
        step = spec.closing_speed * spec.timestep
        assert gap - step <= skipped.after_first_step[0] < 0.5 * whole.after_first_step[0]
    assert [r.status for r in jumped] == [r.status for r in default] == ["held"] * N_TRIALS
    assert sum(r.n_steps for r in jumped) < sum(r.n_steps for r in default)


@pytest.mark.parametrize("engine", ENGINES)
def test_fingers_closing_on_nothing_have_no_approach_to_skip(engine):
    """Without a part within the stroke the close runs whole, to the end stop."""
    spec = _magnet_specs()[0]
    far = replace(spec, object_pose=np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0]))
    whole = run_trial(far, engine)
    skipped = run_trial(replace(far, approach_gap=1.0e-3), engine)
    assert skipped.n_steps == whole.n_steps and skipped.status == whole.status
