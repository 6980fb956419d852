"""The measurement scripts of benchmarks/ that the docs cite run, on the smallest inputs
that still exercise them, and measure what they say they measure.

Each test loads its script by path (``load_benchmark``), calls its measurement with
tiny trial counts (the magnet where the script allows; the trapezoid without its worn
variants, whose stage 1 takes a fifth of a second, where it needs part-shaped fingers)
and asserts the result's shape and a physical or logical property that a broken
script or a broken hook would fail: a watcher that changes nothing, a setting that
reaches the trials and comes back afterwards, the same trials whichever way they are
mapped. The figures of the docs come from the scripts' full runs, not from these.
"""

from __future__ import annotations

import dataclasses
import math
import re
import struct

import numpy as np
import pytest

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import ENGINES, mujoco_trial, mujoco_world, protocol, trial, world
from gripopt.task import load_task
from tests.conftest import MAGNET, ROOT, load_benchmark

TRAPEZOID = ROOT / "tasks" / "trapezoid_eol.yaml"
#: The trapezoid without its worn variants: the nominal part's trials alone.
NOMINAL_ONLY = ["object.variants=[]"]
TILTED = ("disc-flat", "Ry+5deg")


def test_every_cited_script_exists_and_every_script_is_run_by_a_test():
    """The docs cite benchmarks/ scripts as the commands behind their figures: each one
    cited exists, each one there is loaded by a test, and docs/ keeps prose and figures."""
    texts = [
        p.read_text()
        for p in (
            *ROOT.glob("docs/*.md"),
            ROOT / "README.md",
            *ROOT.glob("notebooks/*"),
            *ROOT.rglob("gripopt/**/*.py"),
        )
        if p.is_file()
    ]
    cited = {name for text in texts for name in re.findall(r"benchmarks/(\w+)\.py", text)}
    # (a name with a leading underscore is the scripts' shared module, no measurement)
    scripts = {p.stem for p in (ROOT / "benchmarks").glob("*.py") if not p.stem.startswith("_")}
    assert cited and cited <= scripts, cited - scripts
    tests = "".join(p.read_text() for p in (ROOT / "tests").rglob("test_*.py"))
    loaded = set(re.findall(r"load_benchmark\(\s*\"(\w+)\"", tests))
    assert scripts <= loaded, scripts - loaded
    assert {p.suffix for p in (ROOT / "docs").iterdir() if p.is_file()} <= {".md", ".png"}


SCRIPTS = sorted(p.stem for p in (ROOT / "benchmarks").glob("*.py") if not p.stem.startswith("_"))


@pytest.mark.parametrize("name", SCRIPTS)
def test_every_script_has_a_command_line_that_answers_help(name, monkeypatch, capsys):
    # the commands the docs cite: a broken parser or import would end here
    script = load_benchmark(name, monkeypatch)
    with pytest.raises(SystemExit) as exit_info:
        script.main(["--help"])
    assert exit_info.value.code == 0
    assert "usage:" in capsys.readouterr().out


@pytest.fixture(scope="module")
def scenes():
    """The scripts' shared scenes (benchmarks/_scenes.py)."""
    with pytest.MonkeyPatch.context() as monkeypatch:
        yield load_benchmark("_scenes", monkeypatch)


@pytest.fixture(scope="module")
def magnet_specs():
    """The magnet's trial specs at its start design (the paper's cutout)."""
    task = load_task(MAGNET)
    with Executor(n_jobs=1) as executor:
        return Evaluator(task, executor).specs(task.design)


@pytest.fixture(scope="module")
def trapezoid_task():
    """The trapezoid task without its variants: one task object, so stage 1 runs once."""
    return load_task(TRAPEZOID, NOMINAL_ONLY)


@pytest.fixture(scope="module")
def trapezoid_specs(scenes):
    """Two trials of the trapezoid's stage-1 SMS fingers with the motion sequence."""
    return scenes.stage_one_specs(TRAPEZOID, 2, NOMINAL_ONLY)


def test_stage_one_specs_spread_over_the_trial_set_at_stage_ones_design(scenes, trapezoid_task):
    every = scenes.stage_one_specs(TRAPEZOID, 10**6, NOMINAL_ONLY)
    picked = scenes.stage_one_specs(TRAPEZOID, 3, NOMINAL_ONLY)
    assert len(every) == 17  # 16 factorial poses and the reference
    assert [p.object_pose.tobytes() for p in picked] == [
        every[i].object_pose.tobytes() for i in (0, 8, 16)
    ]
    # the fingers are stage 1's (B*, t*): another design's would be other pieces
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(trapezoid_task, executor)
        selection = evaluator.fingers.stage.selection
        (spec,) = evaluator.specs(
            trapezoid_task.design.with_values({"B": selection.B, "t": selection.t})
        )[:1]
    assert all(np.array_equal(a, b) for a, b in zip(spec.finger_hulls, picked[0].finger_hulls))


def test_approach_skip_jumps_the_fingers_and_saves_steps(
    monkeypatch, magnet_specs, trapezoid_specs
):
    script = load_benchmark("approach_skip_check", monkeypatch)
    rows = script.measure({"magnet": magnet_specs[:2], "trapezoid": trapezoid_specs[:1]})
    assert [(r["scene"], r["when"]) for r in rows] == [
        (scene, when) for scene in ("magnet", "trapezoid") for when in script.WHEN
    ]
    by = {(r["scene"], r["when"]): r for r in rows}
    for scene in ("magnet", "trapezoid"):
        at_once = by[(scene, "at once")]
        assert at_once["steps_jumped"] < at_once["steps_full"]
        assert at_once["same_status"] == at_once["n_trials"]
    # The magnet floats at rest until grasped: the jump changes nothing but the steps.
    assert max(by[("magnet", "at once")]["shifts_mm"]) < 1e-3
    # The trapezoid rests on the table: the trial amplifies the changed close.
    assert max(by[("trapezoid", "at once")]["shifts_mm"]) > 1e-4
    assert "jump at once: 2 trials" in script.format_row(by[("magnet", "at once")])


def test_chunk_balance_maps_the_same_trials_both_ways(monkeypatch):
    script = load_benchmark("chunk_balance", monkeypatch)
    result = script.measure(MAGNET, repeats=1, n_trials=2)
    n_items = result["n_items"]
    assert result["variable"] == "d" and n_items == result["n_designs"] * 3
    equal, shrinking = result["chunks"]["equal chunks"], result["chunks"]["shrinking"]
    assert sum(equal) == sum(shrinking) == n_items
    assert len(set(equal[:-1])) == 1 and shrinking == sorted(shrinking, reverse=True)
    assert shrinking[-1] == 1 and equal[0] == shrinking[0]
    maps = result["maps"]
    assert [m["way"] for m in maps] == ["equal chunks", "shrinking"]
    assert maps[0]["statuses"] == maps[1]["statuses"]  # the same trials in the same order
    for m in maps:
        work = sum(m["costs"])
        for finish in m["replayed"].values():
            assert work / script.N_WORKERS - 1e-12 <= finish <= work + 1e-12
    assert "replayed: equal chunks" in script.format_result(result)


def test_close_check_keeps_what_coulomb_friction_keeps_and_impratio_one_does_not(monkeypatch):
    script = load_benchmark("close_check", monkeypatch)
    groove = script.GROOVES[:1]  # the 90 deg groove, the disc turned 5 deg
    impratio = mujoco_world.IMPRATIO
    rows = script.measure(grooves=groove, turns=(5.0,))
    assert [(r["engine"], r["status"]) for r in rows] == [("pybullet", "held"), ("mujoco", "held")]
    for row in rows:
        assert row["coulomb"] <= row["after_close"] <= row["placed"] + math.radians(0.1)
        assert row["coulomb"] < row["hertz"] <= row["placed"]  # a real finger sinks less
    (soft,) = script.measure(impratio=1, grooves=groove, turns=(5.0,), engines=("mujoco",))
    assert soft["after_close"] < rows[1]["after_close"] - math.radians(1.0)
    assert mujoco_world.IMPRATIO == impratio == 10.0  # the engine's setting is back
    table = script.format_table(rows, mujoco_world.IMPRATIO)
    assert table.count("| 90 deg groove | 5° |") == 2 and "no levelling slide" in table


def test_close_check_runs_each_close_from_nudged_starts_too(monkeypatch):
    """The 90 deg groove, the disc turned 5 deg, from 7 starts 0.1 um apart: MuJoCo keeps
    Coulomb's turn from each; pybullet's turns spread over more than 0.1 deg (the close
    is chaotic there), and the table counts the starts that keep it."""
    script = load_benchmark("close_check", monkeypatch)
    label, scene, angle = script.GROOVES[0]
    spread = {}
    for engine in ENGINES:
        starts = script.nudged(scene, 5.0, angle, engine)
        assert len(starts) == 7 and all(s["status"] == "held" for s in starts)
        turns = [s["after_close"] for s in starts]
        spread[engine] = max(turns) - min(turns)
        if engine == "mujoco":
            assert all(s["coulomb"] <= s["after_close"] for s in starts)
        row = {"groove": label, "placed": math.radians(5.0), "engine": engine, "nudged": starts}
        kept = sum(s["coulomb"] <= s["after_close"] for s in starts)
        assert f"| {engine} | {kept} of 7 |" in script.format_nudges([row])
    assert spread["pybullet"] > math.radians(0.1)


def test_static_hold_nudges_runs_a_case_from_its_start_and_nudged_starts(monkeypatch):
    """The disc clamped on a flat finger, from its start and 2 nudges: the starts are
    where the test's is and 0.1 um from it, and a clamped disc stays within the limits."""
    script = load_benchmark("static_hold_nudges", monkeypatch)
    pose = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    starts = script.nudged_starts(pose, 4)
    assert (starts[0] == pose).all()
    moved = [s[:3] - pose[:3] for s in starts[1:]]
    assert np.allclose(moved, [[1e-7, 0, 0], [0, -1e-7, 0], [0, 0, 1e-7], [-2e-7, 0, 0]])
    rows = script.measure("pybullet", "disc-flat", "reference", [None, 1e-3], 2)
    assert [row["gap"] for row in rows] == [None, 1e-3]
    max_move, max_turn = script.hold_limits("reference")
    for row in rows:
        assert len(row["turns"]) == len(row["moves"]) == 3
        assert max(row["turns"]) <= max_turn and max(row["moves"]) <= max_move
    text = script.format_rows(rows, "reference")
    assert "whole approach" in text and "gap 1 mm" in text and "past the limits: 0 of 3" in text


def test_trial_costs_groups_a_stores_trials_by_design_and_variant(monkeypatch, tmp_path):
    """Two evaluations in a store: each (evaluation, variant) is a row, and the long
    trials' share of the wall time is theirs."""
    from gripopt.search.store import Store

    script = load_benchmark("trial_costs", monkeypatch)
    with Store(tmp_path) as store:
        for key, family, sims in (("a" * 64, "flat", (6.0, 1.0)), ("b" * 64, "sms", (1.0,))):
            trials = [
                {"variant": v, "sim_time": sim, "wall_time": sim / 10} for v, sim in enumerate(sims)
            ]
            store.put_evaluation(key, {"design": {"family": family}}, trials)
    rows = script.measure(tmp_path)
    assert [(r["family"], r["variant"], r["sim"]) for r in rows] == [
        ("flat", 0, [6.0]),
        ("flat", 1, [1.0]),
        ("sms", 0, [1.0]),
    ]
    share = script.long_share(rows, 3.0)
    assert share["n_long"] == 1 and share["n_trials"] == 3
    assert share["share"] == pytest.approx(0.6 / 0.8)
    assert "1 of 3 trials simulate more than 3 s" in script.format_rows(rows, 3.0)


def test_close_stalls_times_each_close_on_both_engines(monkeypatch):
    script = load_benchmark("close_stalls", monkeypatch)
    specs = script.concept_specs(load_task(MAGNET), ("flat",), 3)
    rows = script.measure(specs)
    assert [(r["engine"], r["family"]) for r in rows] == [("pybullet", "flat"), ("mujoco", "flat")]
    for row in rows:
        assert row["counts"] == {("held", "stalled"): 3}
        # flat fingers close on the disc and stall there, well before the time limit
        assert all(0.0 < d < 0.5 * row["limit"] for d in row["durations"])
        assert row["tail_speeds"] == []
    assert "close median" in script.format_row(rows[0])


def test_concepts_figure_draws_the_docs_figure(monkeypatch, tmp_path):
    script = load_benchmark("concepts_figure", monkeypatch)
    out = script.draw(tmp_path / "concepts.png")
    header = out.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    size = struct.unpack(">II", header[16:24])
    assert size == struct.unpack(">II", script.FIGURE.read_bytes()[16:24]) == (1320, 506)


def test_coordinator_costs_time_the_imports_the_pool_and_the_scoring(monkeypatch):
    script = load_benchmark("coordinator_costs", monkeypatch)
    (seconds,) = script.import_seconds(script.WORKER_MODULE, n=1)
    assert 0.0 < seconds < 30.0
    task = load_task(MAGNET)
    first, second = script.pool_costs(task, n_trials=1)
    assert first > 0.0 and second > 0.0
    costs = script.scoring_costs(task, n_trials=2, repeats=2)
    assert costs["n_trials"] == 3  # 2 perturbed trials and the reference
    assert 0.0 < costs["records"] < costs["score"]  # the records are part of the scoring


def test_cruise_jitter_check_skips_a_jittering_cruise_within_the_budget(
    monkeypatch, trapezoid_task
):
    script = load_benchmark("cruise_jitter_check", monkeypatch)
    rule = protocol.jitters_in_place
    # The first trial whose part jitters in the 30 mm fingers, on a 100 mm motion
    # (shorter); which one does is chaos, so the first six are tried in turn.
    for wide in script.wide_specs(trapezoid_task)[:6]:
        spec = dataclasses.replace(wide, motion_distance=0.1)
        m = script.measure([spec])
        assert protocol.jitters_in_place is rule  # the protocol's rule is back
        if m["fired"]:
            break
    (full,), (skipped,) = m["full"], m["skipped"]
    assert m["fired"] >= 1 and skipped.n_steps < full.n_steps
    assert skipped.status == full.status == "held"
    assert math.dist(full.pose_after_motion[:3], skipped.pose_after_motion[:3]) < 0.05e-3
    result, cruises = script.trace(spec)
    assert result.n_steps == full.n_steps  # the trace runs the cruises whole, like "without"
    np.testing.assert_array_equal(result.pose_after_motion, full.pose_after_motion)
    assert len(cruises) == 3 and all(len(poses) >= 3 for poses in cruises)  # lift, out, back
    assert "the rule fired" in script.format_measurement(m, script.WIDTH)
    assert script.format_trace(result, cruises).count("cruise ") == 3


def test_cruise_skip_check_agrees_with_the_full_cruise(monkeypatch):
    script = load_benchmark("cruise_skip_check", monkeypatch)
    design, specs = script.task_specs(MAGNET, "cutout", 3)
    m = script.measure(specs)
    for full, skipped, nudged in zip(m["full"], m["skipped"], m["nudged"]):
        assert full.status == skipped.status == nudged.status == "held"
        assert skipped.n_steps < full.n_steps
        shift, turn = script.difference(full, skipped)
        assert shift < 0.05 and turn < 0.05  # mm, deg: the skipping's tolerance
        assert all(map(math.isfinite, script.difference(full, nudged)))
    assert script.format_measurement(m, "pybullet", design).count("held/held/held") == 3


def test_engine_step_cost_times_trials_and_a_mujoco_step(monkeypatch):
    script = load_benchmark("engine_step_cost", monkeypatch)
    specs = script.magnet_specs(2)
    rows = script.trial_costs(specs, repeats=1)
    assert [(r["engine"], r["skip_cruise"]) for r in rows] == [
        (engine, skip) for engine in ("pybullet", "mujoco") for skip in (True, False)
    ]
    for skipping, full in zip(rows[::2], rows[1::2]):
        assert 0 < skipping["steps"] < full["steps"] and skipping["seconds"] > 0
    costs = script.mujoco_step_costs(specs[0], number=50)
    assert list(costs) == ["mj_step", "blow-up checks", "slip check"]
    # seconds a step, not milliseconds: a sanity bound, far from what a loaded machine gives
    assert all(0.0 < seconds < 0.1 for seconds in costs.values())


def test_finger_build_time_builds_the_same_fingers_both_ways(monkeypatch, trapezoid_task):
    script = load_benchmark("finger_build_time", monkeypatch)
    designs = script.feasible_slice(trapezoid_task, max_designs=1)
    assert len(designs) == 1 and designs[0].family == "sms"
    m = script.measure(trapezoid_task, designs, repeats=1)  # raises if the fingers differ
    assert len(m["serial"]) == 1 and len(m["serial"][0]) == 1 and len(m["parallel"]) == 1
    assert m["serial"][0][0] > 0.0 and m["parallel"][0] > 0.0


def test_finger_pieces_are_the_body_exactly_and_coacd_runs(monkeypatch):
    script = load_benchmark("finger_pieces", monkeypatch)
    (row,) = script.measure([("trapezoid sms", TRAPEZOID, NOMINAL_ONLY)])
    assert row["collision_model"] == "exact" and row["seconds"] > 0.0
    for side in script.SIDES:
        pieces = row["sides"][side]["pieces"]
        assert 1 <= len(pieces) <= 32
        body = script.body_of(pieces)  # what --coacd decomposes
        hulls = sum(script.trimesh.convex.convex_hull(p).volume for p in pieces)
        assert body.is_watertight and body.volume == pytest.approx(hulls, rel=1e-6)
    box = script.trimesh.creation.box((0.01, 0.02, 0.03))
    seconds, n_pieces, proud = script.coacd_pieces(box)
    assert n_pieces == 1 and 0.0 <= proud < 1e-4 and seconds > 0.0
    assert "exact pieces" in script.format_rows([row])


def test_groove_contacts_counts_points_per_piece_and_restores_the_engine(monkeypatch):
    script = load_benchmark("groove_contacts", monkeypatch)
    before = (mujoco_trial.STICK, mujoco_world.NOSLIP_ITERATIONS)
    rows = script.measure(cases=(TILTED,), runs=script.RUNS[:3])
    assert [r["run"] for r in rows] == [run[0] for run in script.RUNS[:3]]
    for row in rows:
        assert row["status"] == "held" and sum(row["contacts"].values()) >= 2
    mujoco_pieces = set(rows[1]["contacts"])
    assert any(p.startswith("left") for p in mujoco_pieces)
    assert any(p.startswith("right") for p in mujoco_pieces)
    # the stick state holds the tilted disc; MuJoCo's soft friction alone levels it
    assert rows[1]["turn"] < 0.01 < rows[2]["turn"]
    assert (mujoco_trial.STICK, mujoco_world.NOSLIP_ITERATIONS) == before == (True, 0)


def test_kept_server_gives_the_same_trials_as_a_server_per_chunk(monkeypatch):
    script = load_benchmark("kept_server", monkeypatch)
    opened, reset = script.server_costs(3)
    # Both are measured wall times; which is cheaper is the script's figure, not a test's
    # (a timed assertion fails on a loaded machine: CI saw a reset at 1.7 ms against 1.3 ms).
    assert 0.0 < reset < 1.0 and 0.0 < opened < 1.0
    variable, n_designs, specs = script.slice_specs(load_task(MAGNET), n_trials=1)
    assert variable == "d" and len(specs) == 2 * n_designs
    m = script.measure(specs, repeats=1)  # raises if the two ways differ
    assert m["n_chunks"] >= 2
    assert [len(seconds) for seconds in m["seconds"].values()] == [1, 1]


def test_mujoco_hold_sweep_sets_mujoco_for_its_trials_only(monkeypatch):
    script = load_benchmark("mujoco_hold_sweep", monkeypatch)
    before = (mujoco_trial.STICK, mujoco_world.IMPRATIO, mujoco_world.RIGID_IMPEDANCE)
    engine = script.sweep(10.0, 0, (0.99, 0.999, 1e-3), cases=(TILTED,))
    soft = script.sweep(1.0, 0, (0.99, 0.999, 1e-3), cases=(TILTED,))
    assert before == (mujoco_trial.STICK, mujoco_world.IMPRATIO, mujoco_world.RIGID_IMPEDANCE)
    # impratio 1 lets MuJoCo's soft friction level the tilted disc more (docs/crosscheck.md)
    assert 0.0 < engine["tilt"] < soft["tilt"] and engine["depth"] > 0.0
    assert engine["failures"] == []
    assert "flat-face tilt levelled" in script.format_sweep(soft)
    assert script.setting("1,3,0.99,0.999,1e-3,2") == (1.0, 3, (0.99, 0.999, 1e-3), 2.0)


def test_mujoco_pair_probe_rewrites_the_models_of_its_trials_and_crosschecks(monkeypatch):
    script = load_benchmark("mujoco_pair_probe", monkeypatch)
    engine_model, stick = mujoco_trial.model_xml, mujoco_trial.STICK
    with script.probed(script.SETTING):
        paired = mujoco_trial.model_xml
        held = script.static_hold(cases=(TILTED,))
        after_hold = paired.rewritten
        ((name, figures),) = script.crosschecks(
            [("magnet", MAGNET, ("d=5mm,w=0mm,alpha1=90deg,alpha2=90deg",))], n_trials=1
        )
    assert mujoco_trial.model_xml is engine_model and mujoco_trial.STICK is stick
    assert held["failures"] == [] and len(held["tilted"]) == 1
    assert after_hold >= 1
    # the crosscheck's MuJoCo trials ran in this process, on the probe's models
    assert paired.rewritten > after_hold
    assert name == "magnet" and 0.0 <= figures["total_agreement"] <= 1.0
    assert len(figures["designs"]) >= 2  # the design and the concepts
    assert "agreement" in script.format_crosscheck(name, figures)


def test_ranking_ranks_the_v_groove_above_flat_fingers_on_every_seed(monkeypatch):
    script = load_benchmark("ranking", monkeypatch)
    designs = {name: script.DESIGNS[name] for name in ("deepV", "flat")}
    rows = script.measure(seeds=(1, 2), designs=designs, n_trials=2, jobs=1)
    assert [(r["seed"], r["design"]) for r in rows] == [
        (1, "flat"),
        (1, "deepV"),
        (2, "flat"),
        (2, "deepV"),
    ]
    assert all(r["n_trials"] == 2 and 0.0 <= r["f"] <= 1.0 for r in rows)
    totals = script.totals(rows, ("deepV", "flat"))
    assert totals["holds"] and totals["gap"] > 0.0 and totals["spread"] >= 0.0
    assert "ranking deepV > flat on every seed: True" in script.format_rows(rows, ("deepV", "flat"))


def test_ratio_floor_splits_each_trial_into_physics_and_the_rest(
    monkeypatch, magnet_specs, trapezoid_specs
):
    script = load_benchmark("ratio_floor", monkeypatch)
    step = world.step
    scenes = {"magnet": magnet_specs[:2], "trapezoid": trapezoid_specs[:1]}
    rows = script.measure(scenes, repeats=1)
    assert world.step is step  # the timer is off again
    for name, ((wall, stepping, steps),) in rows.items():
        assert 0.0 < stepping < wall and steps > 100, name
    (ratio,), (floor,) = script.ratios_of(rows)
    assert 0.0 < floor < ratio
    assert "stepSimulation alone" in script.format_rows(rows, {"magnet": 2, "trapezoid": 1})


def test_solved_contacts_leave_no_trial_changed(monkeypatch, magnet_specs, trapezoid_specs):
    script = load_benchmark("solved_contacts", monkeypatch)
    default = trial.SOLVED_APPROACH_SPEED
    magnet = script.measure(magnet_specs[:2])
    trapezoid = script.measure(trapezoid_specs[:1])
    assert default == trial.SOLVED_APPROACH_SPEED
    assert magnet["same"] == 2 and trapezoid["same"] == 1  # bit for bit
    assert magnet["left_out"] == 0.0 < trapezoid["left_out"] < 1.0
    for m in (magnet, trapezoid):
        assert 0.0 < m["farthest_active"] <= m["limit"]  # no acting point was left out
    assert "the same bit for bit" in script.format_measurement("magnet", magnet)


def test_solver_stop_check_reaches_the_solver(monkeypatch, trapezoid_specs):
    script = load_benchmark("solver_stop_check", monkeypatch)
    parameters = dict(world.ENGINE_PARAMETERS)
    (row,) = script.measure(trapezoid_specs[:1], [1e-7])
    assert parameters == world.ENGINE_PARAMETERS
    assert row["n_trials"] == 1 and row["same_status"] == 1
    # stopping the solver early changes the trial: the threshold reached pybullet
    assert max(row["shifts_mm"]) > 0.0 or row["steps"] != row["steps_full"]
    assert "threshold 1e-07" in script.format_row(row)


def test_step_checks_time_the_reads_of_a_final_state(monkeypatch):
    script = load_benchmark("step_checks", monkeypatch)
    m = script.measure(script.slice_middle_spec(), n_calls=100)
    assert m["status"] == "held" and m["n_steps"] > 0 and m["contact_points"] >= 2
    assert list(m["reads"]) == ["part pose", "part velocity", "contact points", "TCP pose"]
    times = [t for pair in m["reads"].values() for t in pair] + [m["checks"], m["slip_check"]]
    assert all(0.0 < t < 1e3 for t in times)  # µs a call
    assert "the checks after a step" in script.format_measurement(m)


def test_stick_state_counts_stuck_steps_and_compares_its_variants(monkeypatch):
    script = load_benchmark("stick_state", monkeypatch)
    before = (mujoco_trial.STICK, mujoco_trial.STUCK_CONDIM)
    engine = script.measure({}, cases=(TILTED,))
    kept = script.measure(script.VARIANTS["sliding friction on while stuck"], cases=(TILTED,))
    without = script.measure(script.VARIANTS["no stick state"], cases=(TILTED,))
    assert (mujoco_trial.STICK, mujoco_trial.STUCK_CONDIM) == before == (True, 1)
    for m in (engine, kept, without):
        c = m["box_counts"]
        assert c[3] <= c[2] <= c[0] and c[1] <= c[0]
        assert m["box"].status == "held" and m["closed_form"] > 0.0
    assert engine["counts"][2] > 0 and without["counts"][2] == 0  # never stuck without it
    assert engine["tilt"] < without["tilt"]  # the stick state holds the tilt
    # with the sliding friction kept, the fingers bounce off the stuck box (docs/decisions.md)
    assert kept["box_counts"][3] > engine["box_counts"][3] == 0
    assert "box at 1.03x" in script.format_measurement("engine", engine)


def test_trial_phases_split_every_step_between_the_phases(monkeypatch):
    script = load_benchmark("trial_phases", monkeypatch)
    task = load_task(MAGNET)
    design, specs = script.start_specs(task, 2)
    m = script.measure(specs)
    assert [len(rows) for rows in m["rows"].values()] == [2, 2]
    settle = round(specs[0].settle_time / specs[0].timestep)
    for i, result in enumerate(m["results"]):
        close, carry = m["rows"]["close"][i], m["rows"]["carry"][i]
        assert close[0] + settle + carry[0] == result.n_steps  # every step in a phase
        assert close[1] > 0.0 and carry[1] > 0.0
    text = script.format_measurement(task, design, m)
    assert "outcomes: {'held': 2}" in text
    assert f"{sum(r.n_steps for r in m['results']):,} steps in all" in text


def test_trial_phases_takes_a_protocol_setting(monkeypatch, capsys):
    script = load_benchmark("trial_phases", monkeypatch)
    assert script.main([str(MAGNET), "2", "--set", "evaluation.rest_time=20 ms"]) == 0
    assert "2 trials" in capsys.readouterr().out


def test_validation_intervals_are_the_same_on_the_workers(monkeypatch, tmp_path):
    from gripopt.search.run import run_search
    from gripopt.search.store import Store

    script = load_benchmark("validation_intervals", monkeypatch)
    overrides = [
        "evaluation.n_trials=2",
        "optimizer.method=coordinate",
        "optimizer.n_points=2",
        "optimizer.max_passes=1",
    ]
    task = load_task(MAGNET, overrides)
    with Store(tmp_path) as store, Executor(n_jobs=1) as executor:
        assert run_search(task, Evaluator(task, executor), store, tmp_path).status == "completed"
    m = script.measure(task, tmp_path, repeats=1)  # raises if the intervals differ
    assert m["n_intervals"] >= 2 and len(m["times"]) == 1
    assert all(low <= high for low, high in m["intervals"])


def test_foreign_parts_run_to_the_end_on_a_cold_cache_of_their_own(monkeypatch):
    import os

    script = load_benchmark("foreign_parts", monkeypatch)
    cache = os.environ.get("GRIPOPT_CACHE")
    tiny = (
        "evaluation.n_trials=1",
        "optimizer.method=coordinate",
        "optimizer.n_points=2",
        "optimizer.max_passes=1",
        "sms.grid_points=6",
    )
    (row,) = script.measure(("random_urdfs/588",), ("sms",), tiny)
    assert os.environ.get("GRIPOPT_CACHE") == cache  # the user's cache setting is back
    assert row["completed"] and row["seconds"] > 0 and row["simulated"] >= 1
    assert set(row["best"]) == {"B", "t"} and 0.0 <= row["f"] <= 1.0
    assert "random_urdfs/588   sms        completed" in script.format_rows([row])
