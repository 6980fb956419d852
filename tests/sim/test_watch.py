"""A watcher sees a trial's phases and steps and changes nothing (``gripopt.sim``'s ``watch``).

The measurement scripts of benchmarks/ look inside running trials through this hook
alone. These tests hold its promises on both engines: the phases come in their order
and once each, the watcher is called after every step the result counts, what it reads
through the attempt's public names agrees with the result, and a trial watched is the
same trial, bit for bit, as one that is not.
"""

from __future__ import annotations

import numpy as np
import pytest

from gripopt.sim import ENGINES, mujoco_trial, mujoco_world, run_trial
from gripopt.sim.protocol import PHASES, friction_slip
from tests.sim.test_solved_contacts import _fields
from tests.sim.test_trial import FRICTION_LIMIT, box_spec, slip_force


class Recorder:
    """Every phase the watcher saw with the step it started at; the steps seen; and
    the readings at the end."""

    def __init__(self):
        self.phases: list[tuple[str, int]] = []
        self.steps: list[int] = []
        self.close_speeds: list[float] = []
        self.at_end: dict = {}

    def __call__(self, attempt) -> None:
        if attempt.n_steps == attempt.phase_start:  # a phase starts
            self.phases.append((attempt.phase, attempt.n_steps))
            if attempt.phase == "end":
                attempt.check()  # a held part has not left the physical: no exception
                self.at_end = {
                    "pose": attempt.object_in_tcp(),
                    "fingers": attempt.touched_fingers(),
                    "slipped": attempt.has_slipped(),
                }
            return
        self.steps.append(attempt.n_steps)
        if attempt.phase == "close":
            self.close_speeds.append(attempt.finger_speed())


@pytest.mark.parametrize("engine", ENGINES)
def test_a_watcher_sees_every_phase_and_step_and_changes_no_trial(engine):
    spec = box_spec(10.0)
    recorder = Recorder()
    watched = run_trial(spec, engine, watch=recorder)
    assert _fields(watched) == _fields(run_trial(spec, engine))
    assert watched.status == "held"
    assert [phase for phase, _ in recorder.phases] == list(PHASES)
    starts = [step for _, step in recorder.phases]
    assert starts[0] == 0 and starts == sorted(starts)
    # after every step, once: the steps seen are 1, 2, ... up to the result's count
    assert recorder.steps == list(range(1, watched.n_steps + 1))
    # the fingers close at the closing speed and end the close stalled on the cube
    assert max(recorder.close_speeds) == pytest.approx(spec.closing_speed, rel=0.05)
    assert abs(recorder.close_speeds[-1]) < 0.02 * spec.closing_speed
    np.testing.assert_array_equal(recorder.at_end["pose"], watched.pose_after_motion)
    assert recorder.at_end["fingers"] == {0, 1} and not recorder.at_end["slipped"]


@pytest.mark.parametrize("engine", ENGINES)
def test_a_part_that_slips_out_ends_its_phases_early(engine):
    dropped = Recorder()
    result = run_trial(box_spec(0.5 * FRICTION_LIMIT), engine, watch=dropped)
    assert result.status == "failure"
    phases = [phase for phase, _ in dropped.phases]
    assert phases[:3] == ["close", "settle", "carry"] and phases[-1] == "end"
    assert "hold" not in phases  # the slip ended the carry on the lift


def test_the_stick_state_shows_and_its_contacts_only_press(monkeypatch):
    """While MuJoCo's stick state holds the part its finger contacts take
    ``STUCK_CONDIM`` (they only press); the variant that keeps their sliding friction
    (``benchmarks/stick_state.py``) is that constant set to ``FINGER_CONDIM``."""
    spec = box_spec(1.03 * slip_force(box_spec(1.0)))  # held, near its friction limit

    def condims_while_stuck():
        seen = set()

        def watch(attempt):
            if attempt.is_stuck:
                fingers = sorted(attempt.finger_of_geom)
                seen.update(attempt.model.geom_condim[fingers].tolist())

        return seen, mujoco_trial.run_trial(spec, watch)

    pressing, engine_result = condims_while_stuck()
    assert pressing == {mujoco_trial.STUCK_CONDIM} == {1}
    monkeypatch.setattr(mujoco_trial, "STUCK_CONDIM", mujoco_world.FINGER_CONDIM)
    sliding, _ = condims_while_stuck()
    assert sliding == {mujoco_world.FINGER_CONDIM}
    # the engine's setting holds the box at 1.03x the force that slides it the drop
    # distance, and slides it about as far as the closed form says (docs/crosscheck.md)
    assert engine_result.status == "held"
    slide = engine_result.pose_after_motion[2] - engine_result.pose_after_close[2]
    assert slide == pytest.approx(friction_slip(spec, spec.grip_force), rel=0.2)
