"""Cruise skipping (``evaluation.skip_cruise``) against the full cruise, trial by trial.

At constant velocity the gripper frame is inertial, so cutting a cruise short once the
part has settled must not change what is measured in the TCP frame. These tests run the
same trials with and without skipping, on each engine, on four scenes: the magnet (lift
only), and the trapezoid with the motion sequence in SMS and in nominal_cut fingers
(stage 1's B*, t*) and in SMS fingers 30 mm wide, where the part jitters in place
through the cruises (``cruise.jitters_in_place``).

How exact "exact" can be is set by the simulator itself: the hard braking of the motion
sequence amplifies any state difference near the friction limit, and skipping changes the
state at the start of braking by up to its drift budget (0.025 mm, 0.025 deg). With
friction anchors (``world.set_friction``) a clamped part no longer creeps, so skipping
fires early and trial by trial the final poses agree within 0.2 um and 0.02 deg on the
magnet and the SMS trapezoid; on the nominal_cut trapezoid 19 of 20 trials agree within
0.05 mm and 0.05 deg and one differed by 0.11 mm and 0.30 deg (measured with CoACD finger
pieces, before the exact ones of docs/decisions.md). On MuJoCo (``python
benchmarks/cruise_skip_check.py nominal_cut 20 mujoco``) all 20 nominal_cut trials agree within
0.3 um and 0.0002 deg with a third of the steps; in the SMS fingers the part keeps
chattering in MuJoCo's soft insert contacts, so skipping fires in 3 of 20 trials only
(and changes nothing). With the exact pieces of every body (2026-12-24, 23:00) 2 of the
19 held trials in MuJoCo's 30 mm SMS fingers amplify (0.07 mm and 0.39 mm apart; the
other 17 within 0.02 mm and 0.04 deg). So the tests ask every outcome class to be
identical, all but a tenth of the 20 trials to agree outright, and the medians -- the
figures the SMS comparison reports -- to agree within the tolerance or, where one of
those amplifying trials sits at the median, within their paired bootstrap interval
(the rule of ``benchmarks/protocol_check.py``; measured with polyhedral contacts: one of
the 19 held trials of pybullet's 30 mm SMS fingers ends 0.3 deg apart and moves the
median rotation error by 0.09 deg). The motion is
shortened to 100 mm (still a 0.8 s cruise each way) to keep the full-cruise runs cheap.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from gripopt.common.poses import rotation_angle_between
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import ENGINES, cruise, protocol, run_trials
from gripopt.sim.cruise import (
    CRUISE_DRIFT_ANGLE,
    CRUISE_DRIFT_POSITION,
    CYCLE_POSITION,
    JITTER_ANGLE,
    JITTER_SAMPLES,
    cruise_steps,
    is_settled,
    jitters_in_place,
    settled_cycle,
)
from gripopt.sim.protocol import REST_TIME, speed_profile
from gripopt.task import TaskError, load_task
from tests.conftest import ROOT

TASKS = ROOT / "tasks"

N_TRIALS = 20
POSITION_TOLERANCE = 0.05e-3  # m
ANGLE_TOLERANCE = math.radians(0.05)
MAX_ROCKING_SEARCH = 12  # trials searched from the end of the set for one that rocks
WIDE_B = 0.030  # m, the widest fingers of the trapezoid's B slice but one


def _stage1_specs(overrides: list[str]):
    """The first trials (with their variants) of the trapezoid in stage 1's fingers."""
    task = load_task(
        TASKS / "trapezoid_eol.yaml", ["evaluation.motion_distance=100 mm", *overrides]
    )
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        selection = evaluator.fingers.stage.selection
        design = task.design.with_values({"B": selection.B, "t": selection.t})
        return evaluator.specs(design)[:N_TRIALS], evaluator.trials.variants[:N_TRIALS]


def _magnet_specs():
    task = load_task(TASKS / "magnet.yaml", ["finger.d=1 mm", "finger.w=2.4 mm"])
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        return evaluator.specs(task.design)[:N_TRIALS], evaluator.trials.variants[:N_TRIALS]


def _wide_specs():
    """Trials spread over the trapezoid's set (every variant) in SMS fingers 30 mm wide,
    where parts jitter in place through the cruises instead of coming to rest."""
    task = load_task(TASKS / "trapezoid_eol.yaml", ["evaluation.motion_distance=100 mm"])
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        thickness = evaluator.fingers.stage.selection.t
        specs = evaluator.specs(task.design.with_values({"B": WIDE_B, "t": thickness}))
    picks = np.linspace(0, len(specs) - 1, N_TRIALS).round().astype(int)
    return [specs[i] for i in picks], [evaluator.trials.variants[i] for i in picks]


SCENES = {
    "magnet": _magnet_specs,
    "trapezoid_sms": lambda: _stage1_specs([]),
    "trapezoid_nominal_cut": lambda: _stage1_specs(["finger.family=nominal_cut"]),
    "trapezoid_sms_wide": _wide_specs,
}


@pytest.fixture(
    scope="module", params=[(scene, engine) for engine in ENGINES for scene in SCENES], ids="-".join
)
def both_ways(request):
    scene, engine = request.param
    specs, variants = SCENES[scene]()
    full = run_trials([replace(s, skip_cruise=False) for s in specs], engine)
    jitter_rule = protocol.jitters_in_place
    jitter_skips = []

    def counted(poses, skipped_time, rest_time):
        does = jitter_rule(poses, skipped_time, rest_time)
        jitter_skips.append(does)
        return does

    protocol.jitters_in_place = counted
    try:
        skipped = run_trials([replace(s, skip_cruise=True) for s in specs], engine)
    finally:
        protocol.jitters_in_place = jitter_rule
    return scene, variants, full, skipped, sum(jitter_skips)


def _differences(full, skipped):
    """Per held trial: position (m) and angle (rad) between the two final poses."""
    pairs = [(a, b) for a, b in zip(full, skipped) if a.status == "held"]
    shifts = [np.linalg.norm(a.pose_after_motion[:3] - b.pose_after_motion[:3]) for a, b in pairs]
    turns = [rotation_angle_between(a.pose_after_motion, b.pose_after_motion) for a, b in pairs]
    return np.array(shifts), np.array(turns)


def _rotation_errors(variants, results):
    """rad, final orientation of each held trial against its variant's reference trial
    (the first of the variant: the unperturbed grasp) of the same run."""
    first = {v: i for i, v in reversed(list(enumerate(variants)))}
    return np.array(
        [
            rotation_angle_between(r.pose_after_motion, results[first[v]].pose_after_motion)
            for r, v in zip(results, variants)
            if r.status == "held"
        ]
    )


@pytest.mark.slow
def test_outcome_classes_are_identical(both_ways):
    _, variants, full, skipped, _ = both_ways
    assert len(full) >= N_TRIALS
    assert [r.status for r in skipped] == [r.status for r in full]


@pytest.mark.slow
def test_final_poses_agree_within_the_tolerance(both_ways):
    name, _, full, skipped, _ = both_ways
    shifts, turns = _differences(full, skipped)
    assert len(shifts) > 0
    assert np.median(shifts) <= POSITION_TOLERANCE, (name, shifts)
    assert np.median(turns) <= ANGLE_TOLERANCE, (name, turns)
    # Trial by trial, all but a tenth of the set's trials stay inside the tolerance
    # outright; the rest are the amplifying trials of the module docstring.
    is_within = (shifts <= POSITION_TOLERANCE) & (turns <= ANGLE_TOLERANCE)
    assert np.count_nonzero(~is_within) <= 0.1 * N_TRIALS, (name, shifts, turns)


def _medians_agree(a: np.ndarray, b: np.ndarray, tolerance: float) -> bool:
    """The medians of paired samples ``a`` and ``b`` agree: their difference lies within
    ``tolerance``, or the 95 % interval of its paired bootstrap (the same resamples of the
    trials for both) contains 0."""
    if abs(np.median(a) - np.median(b)) <= tolerance:
        return True
    picks = np.random.default_rng(0).integers(0, len(a), size=(1000, len(a)))
    low, high = np.quantile(
        np.median(a[picks], axis=1) - np.median(b[picks], axis=1), [0.025, 0.975]
    )
    return bool(low <= 0.0 <= high)


def test_medians_agree_by_the_tolerance_or_the_paired_bootstrap():
    same = np.linspace(0.0, 0.01, 19)
    one_apart = same.copy()
    one_apart[9] += 0.005  # one trial at the median, far outside the tolerance
    assert _medians_agree(same, one_apart, 1e-4)
    assert not _medians_agree(same, same + 0.005, 1e-4)  # every trial shifted: a bias


@pytest.mark.slow
def test_rotation_errors_agree_within_the_tolerance(both_ways):
    name, variants, full, skipped, _ = both_ways
    errors_full = _rotation_errors(variants, full)
    errors_skipped = _rotation_errors(variants, skipped)
    assert _medians_agree(errors_full, errors_skipped, ANGLE_TOLERANCE), name
    assert np.median(np.abs(errors_full - errors_skipped)) <= ANGLE_TOLERANCE, name


@pytest.mark.slow
def test_the_motion_cruise_is_cut_short(both_ways):
    name, _, full, skipped, _ = both_ways
    steps_full = sum(r.n_steps for r in full)
    steps_skipped = sum(r.n_steps for r in skipped)
    assert steps_skipped <= steps_full
    if name != "magnet":  # the magnet's lift cruise is 0.45 s: there is little to cut
        assert steps_skipped <= 0.9 * steps_full, (steps_skipped, steps_full)


@pytest.mark.slow
@pytest.mark.parametrize(
    "both_ways", [("trapezoid_sms_wide", "pybullet")], indirect=True, ids="-".join
)
def test_parts_jittering_in_place_have_their_cruises_skipped(both_ways):
    """In the 30 mm fingers parts jitter in place through pybullet's cruises: the jitter
    rule must be what cuts them there (the tests above hold it to the tolerance)."""
    _, _, full, skipped, jitter_skips = both_ways
    assert jitter_skips > 0
    assert sum(r.n_steps for r in skipped) < sum(r.n_steps for r in full)


def test_cruise_steps_are_the_plateau_of_a_trapezoid():
    speeds = speed_profile(0.1, 0.1, 2.0, 10.0, 1e-3)
    start, end = cruise_steps(speeds)
    assert np.all(speeds[start:end] == speeds.max())
    assert np.all(speeds[:start] < speeds.max()) and np.all(speeds[end:] < speeds.max())
    assert end - start > 900  # 1 s profile: 50 ms up, 10 ms down
    assert cruise_steps(-speeds) == (start, end)


def test_a_triangular_profile_has_no_cruise():
    speeds = speed_profile(0.001, 1.0, 2.0, 2.0, 1e-3)  # never reaches 1 m/s
    start, end = cruise_steps(speeds)
    assert end - start <= 1


def test_settling_needs_three_poses_and_a_drift_within_budget():
    pose = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    assert not is_settled([pose, pose], 1.0)
    assert is_settled([pose, pose, pose], 10.0)
    # A drift whose extrapolation over the skipped time just fits, then just does not.
    step = CRUISE_DRIFT_POSITION * REST_TIME / 1.0
    drifting = [pose + np.r_[i * step, 0, 0, 0, 0, 0, 0] for i in range(3)]
    assert is_settled(drifting, 0.99)
    assert not is_settled(drifting, 1.01)
    half_turn = 0.5 * CRUISE_DRIFT_ANGLE * REST_TIME / 1.0
    turning = [
        np.r_[0, 0, 0, math.sin(i * half_turn), 0, 0, math.cos(i * half_turn)] for i in range(3)
    ]
    assert is_settled(turning, 0.99)
    assert not is_settled(turning, 1.01)


def _cycling(offsets_um, n_samples):
    """Poses every REST_TIME whose x repeats ``offsets_um`` (um) cyclically."""
    pose = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    return [
        pose + np.r_[offsets_um[i % len(offsets_um)] * 1e-6, 0, 0, 0, 0, 0, 0]
        for i in range(n_samples)
    ]


def test_a_part_in_a_steady_cycle_is_settled_over_its_cycle_only():
    rocking = _cycling([0.0, 5.0, 2.0], 7)  # back every 3 samples, 2-5 um between samples
    assert not is_settled(rocking, 1.0)
    assert not is_settled(rocking, 1.0, cycle=2)
    assert is_settled(rocking, 1.0, cycle=3)
    assert settled_cycle(rocking, 1.0) == 3
    assert settled_cycle(rocking[:6], 1.0) == 0  # a cycle is seen twice before it counts
    # The shortest cycle is the one reported (a 2-cycle also repeats over 4 samples).
    assert settled_cycle(_cycling([0.0, 5.0], 9), 1.0) == 2


def test_a_cycle_must_close_on_itself_not_only_fit_the_drift_budget():
    # Back within 2 um every 3 samples: carried on over 0.1 s that fits the drift budget,
    # but a cycle must close within CYCLE_POSITION (a restless part does so by chance).
    almost = _cycling([0.0, 30.0, 10.0], 7)
    almost[3] = almost[3] + np.r_[2 * CYCLE_POSITION, 0, 0, 0, 0, 0, 0]
    assert 2 * CYCLE_POSITION * 0.1 / (3 * REST_TIME) <= CRUISE_DRIFT_POSITION
    assert not is_settled(almost, 0.1, cycle=3)
    assert settled_cycle(almost, 0.1) == 0


# Never repeats, and each half of a window averages 0 (a jitter without a drift).
JITTER = np.array([-1.0, 0.6, 0.1, 0.3, 0.8, -0.5, -0.9, 0.6])


def _jittering(shift_um, turn_deg, drift_um_per_sample=0.0, n_samples=JITTER_SAMPLES):
    """Poses every REST_TIME jittering up to ``shift_um`` along x and ``turn_deg`` about z
    either side of a fixed pose, plus a steady drift along y."""
    poses = []
    for i in range(n_samples):
        jitter = JITTER[i % len(JITTER)]
        half = 0.5 * math.radians(jitter * turn_deg)
        poses.append(
            np.r_[
                jitter * shift_um * 1e-6,
                i * drift_um_per_sample * 1e-6,
                0.0,
                0.0,
                0.0,
                math.sin(half),
                math.cos(half),
            ]
        )
    return poses


def test_a_part_jittering_in_place_within_the_budget_may_skip():
    # Up to 40 um and 0.024 deg between samples, all within 20 um and 0.012 deg of the
    # mean: neither at rest nor in a closed cycle, by the rules above.
    poses = _jittering(20.0, 0.0119)
    assert settled_cycle(poses, 1.0) == 0
    assert jitters_in_place(poses, 1.0)
    assert not jitters_in_place(poses[:-1], 1.0)  # a whole window is needed


def test_a_jitter_wider_than_the_band_or_drifting_may_not_skip():
    band = 1e6 * CRUISE_DRIFT_POSITION
    assert not jitters_in_place(_jittering(1.1 * band, 0.0), 1.0)
    assert not jitters_in_place(_jittering(0.0, 1.1 * math.degrees(JITTER_ANGLE)), 1.0)
    # A drift of the mean by d per sample, extrapolated over 1 s, is d / REST_TIME.
    fits = 0.99 * band * REST_TIME / 1.0
    assert jitters_in_place(_jittering(5.0, 0.0, fits), 1.0)
    assert not jitters_in_place(_jittering(5.0, 0.0, fits), 1.02)


@pytest.mark.slow
def test_whole_cycles_of_a_rocking_part_are_skipped(monkeypatch):
    """Some trials of the trapezoid's trial set (worn variants, the full 300 mm motion)
    rock in a steady cycle in the insert of SMS fingers 30 mm wide and never come to rest
    during the motion's cruises: skipping whole cycles must cut steps that the rest rule
    keeps and end where the full cruise ends. Measured with polyhedral contacts: 25 of
    the 68 trials rock there, none in stage 1's fingers (before them some of stage 1's
    did). Which trials rock depends on the machine's floating point (the physics is
    bit-identical on one machine, not across machines), so the test takes the last trial
    that does."""
    task = load_task(TASKS / "trapezoid_eol.yaml")
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        thickness = evaluator.fingers.stage.selection.t
        specs = evaluator.specs(task.design.with_values({"B": WIDE_B, "t": thickness}))
    for spec in reversed(specs[-MAX_ROCKING_SEARCH:]):
        (cycles,) = run_trials([spec])
        with monkeypatch.context() as patch:
            patch.setattr(cruise, "MAX_CYCLE", 1)  # the rest rule alone
            patch.setattr(
                protocol, "jitters_in_place", lambda poses, skipped_time, rest_time: False
            )
            (rest_only,) = run_trials([spec])
        if cycles.n_steps < 0.9 * rest_only.n_steps:
            break
    else:
        pytest.fail(f"none of the last {MAX_ROCKING_SEARCH} trials rocks through a cruise")
    (full,) = run_trials([replace(spec, skip_cruise=False)])
    assert cycles.status == full.status == "held"
    assert cycles.n_steps < 0.9 * rest_only.n_steps < full.n_steps
    shift = np.linalg.norm(cycles.pose_after_motion[:3] - full.pose_after_motion[:3])
    assert shift <= POSITION_TOLERANCE
    turn = rotation_angle_between(cycles.pose_after_motion, full.pose_after_motion)
    assert turn <= ANGLE_TOLERANCE


def test_skip_cruise_is_a_task_flag_in_the_evaluation_key():
    on = load_task(TASKS / "magnet.yaml")
    off = load_task(TASKS / "magnet.yaml", ["evaluation.skip_cruise=false"])
    assert on.evaluation.skip_cruise is True and off.evaluation.skip_cruise is False
    with Executor(n_jobs=1) as executor:
        evaluators = [Evaluator(task, executor, n_trials=1) for task in (on, off)]
        keys = {e.key(on.design) for e in evaluators}
        assert len(keys) == 2
        assert [e.specs(on.design)[0].skip_cruise for e in evaluators] == [True, False]


@pytest.mark.parametrize("value", ["1", "'yes'", "0.5"])
def test_skip_cruise_rejects_what_is_not_true_or_false(value):
    with pytest.raises(TaskError, match=r"evaluation.skip_cruise must be true or false"):
        load_task(TASKS / "magnet.yaml", [f"evaluation.skip_cruise={value}"])
