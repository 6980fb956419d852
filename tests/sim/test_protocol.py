"""The protocol's step settings, on both engines: the rest window (``evaluation.rest_time``)
and the carry's step (``evaluation.carry_timestep``).

Whether a setting changes the physics is not for these tests: a grasp is chaotic, so a
protocol change is checked statistically over hundreds of trials
(``benchmarks/protocol_check.py``, docs/performance.md). These check that each setting is
a task field that keys the evaluation, reaches the trial and does what it says.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import ENGINES, run_trials
from gripopt.sim.protocol import REST_TIME, ProtocolTrial
from gripopt.task import TaskError, load_task
from tests.conftest import ROOT

TASKS = ROOT / "tasks"
N_TRIALS = 3


def _magnet_specs():
    """The first trials of the magnet in a shallow slot (held, resting through the lift)."""
    task = load_task(TASKS / "magnet.yaml", ["finger.d=1 mm", "finger.w=2.4 mm"])
    with Executor(n_jobs=1) as executor:
        return Evaluator(task, executor).specs(task.design)[:N_TRIALS]


@pytest.mark.parametrize(
    ("field", "text", "value", "default"),
    [("rest_time", "20 ms", 0.02, REST_TIME), ("carry_timestep", "2 ms", 0.002, None)],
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


@pytest.mark.parametrize("override", ["rest_time=0 ms", "carry_timestep=0 ms"])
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
