"""Uncertainty-aware fingers end to end on the SMS paper's trapezoid (issue: SMS)."""

import csv
import json
from pathlib import Path

import pytest
import trimesh
import yaml

from gripopt import WorkerOptions
from gripopt.cli import main
from gripopt.common.units import to_si
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.task import load_task

TASKS = Path(__file__).resolve().parents[2] / "tasks"
TRAPEZOID = TASKS / "trapezoid_eol.yaml"
FAST = ["evaluation.motion_distance=0 mm", "evaluation.hold_time=0.05 s"]


def test_sms_writes_base_insert_selection_and_plots(tmp_path, capsys):
    out = tmp_path / "sms"
    assert main(["sms", str(TRAPEZOID), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "B* =" in printed and "H =" in printed
    for name in ("left_base", "right_base", "left_insert", "right_insert"):
        mesh = trimesh.load(out / f"{name}.stl")
        assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0, name
    selection = json.loads((out / "selection.json").read_text())
    assert selection["selected"]["A"] >= selection["selected"]["Amin"]
    for name in ("feasibility.png", "envelope.png"):
        assert (out / "plots" / name).read_bytes()[:4] == b"\x89PNG"


def test_sms_fingers_admit_every_variant_by_construction():
    """The unperturbed reference grasp of each of the four variants is never interference."""
    task = load_task(TRAPEZOID, FAST)
    with Executor(n_jobs=2) as executor:
        evaluator = Evaluator(task, executor)
        selection = evaluator.fingers.stage.selection
        design = task.design.with_values({"B": selection.B, "t": selection.t})
        trials = evaluator.trials
        references = [i for i in range(len(trials)) if trials.is_reference[i]]
        assert len(references) == 4
        specs = evaluator.specs(design)
        from gripopt.sim import run_trials

        results = run_trials([specs[i] for i in references])
    assert [r.status for r in results] == ["held"] * 4


def test_nominal_cut_fingers_are_simulated(tmp_path):
    task = load_task(TRAPEZOID, [*FAST, "finger.family=nominal_cut", "sms.grid_points=4"])
    with Executor(n_jobs=2) as executor:
        evaluator = Evaluator(task, executor, n_trials=1)
        evaluation = evaluator.evaluate(task.design.with_values({"B": 0.02, "t": 0.004}))
    assert evaluation.counts["interference"] == 0
    assert evaluation.n_trials == 4 * 16  # factorial: 16 poses per variant


def test_optimize_sms_runs_both_stages(tmp_path, capsys):
    overrides = [
        *FAST,
        "optimizer.method=coordinate",
        "optimizer.n_points=2",
        "sms.grid_points=6",
        "uncertainty.bounds.Rz=0 deg",
        "uncertainty.bounds.Ry=0 deg",
    ]
    args = ["optimize", str(TRAPEZOID), "--out", str(tmp_path)]
    assert main(args + [a for o in overrides for a in ("--set", o)]) == 0
    run_dir = next((tmp_path / "trapezoid_eol").iterdir())
    report = (run_dir / "report.html").read_text()
    assert "stage 1 (SMS selection)" in report and "stage 2" in report
    assert (run_dir / "plots" / "feasibility.png").is_file()
    assert (run_dir / "fingers" / "left_insert.stl").is_file()
    best = yaml.safe_load((run_dir / "best.yaml").read_text())["finger"]
    assert best["family"] == "sms" and set(best) == {"family", "B", "t"}
    # best.yaml gives the run's best design bit for bit (B* is 12.7272... mm), so that
    # evaluating it reproduces the run's figures.
    with open(run_dir / "history.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    top = max(rows, key=lambda row: (float(row["objective"]), -int(row["index"])))
    assert to_si(best["B"], "length") * 1e3 == pytest.approx(float(top["B_mm"]), rel=1e-15)


def test_variants_in_another_frame_are_a_clear_error(tmp_path, capsys):
    shifted = trimesh.load(TASKS / "meshes" / "trapezoid_buildup.stl")
    shifted.apply_translation((200.0, 0.0, 0.0))  # mm: clearly somewhere else
    shifted.export(tmp_path / "far.stl")
    document = yaml.safe_load(TRAPEZOID.read_text())
    document["object"]["mesh"] = str(TASKS / "meshes" / "trapezoid.stl")
    document["object"]["variants"] = [str(tmp_path / "far.stl")]
    path = tmp_path / "task.yaml"
    path.write_text(yaml.safe_dump(document))
    assert main(["sms", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "variant 1" in err and "different frame" in err and "Traceback" not in err


def test_an_empty_feasible_set_names_what_to_relax(tmp_path, capsys):
    code = main(
        ["sms", str(TRAPEZOID), "--out", str(tmp_path), "--set", "sms.holding_force=5000 N"]
    )
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "area" in err


def test_sms_needs_the_sms_family(tmp_path, capsys):
    code = main(["sms", str(TASKS / "magnet.yaml"), "--out", str(tmp_path)])
    assert code == 2
    assert "needs finger.family: sms" in capsys.readouterr().err


def test_baselines_compare_four_concepts_on_four_variants(tmp_path, capsys):
    from gripopt.report.baselines import rotation_error_data

    out = tmp_path / "baselines"
    small = [
        *FAST,
        "uncertainty.bounds.Ry=0 deg",
        "uncertainty.bounds.Rz=0 deg",
        "sms.grid_points=6",
    ]
    args = ["baselines", str(TRAPEZOID), "--out", str(out), "--store", str(tmp_path / "s")]
    assert main(args + [a for o in small for a in ("--set", o)]) == 0
    printed = capsys.readouterr().out
    lines = (out / "baselines.csv").read_text().splitlines()
    assert len(lines) == 1 + 4 * 4  # header + concepts × variants
    assert {line.split(",")[0] for line in lines[1:]} == {"flat", "cutout", "nominal_cut", "sms"}
    assert (out / "plots" / "rotation_error.png").read_bytes()[:4] == b"\x89PNG"
    assert "increase closure -> motion" in printed
    # A second run takes every evaluation from the store.
    assert main(args + [a for o in small for a in ("--set", o)]) == 0
    assert rotation_error_data  # the plot data function is importable for the notebook


def test_rotation_error_data_converts_and_orders():
    import math

    from gripopt.evidence.baselines import BaselineRow
    from gripopt.report.baselines import increase_ranking, rotation_error_data

    rad = math.radians
    rows = [
        BaselineRow("flat", 0, 4, 1.0, 0.2, (rad(1), rad(2), rad(3)), (rad(4), rad(6), rad(8))),
        BaselineRow(
            "sms", 0, 4, 1.0, 0.9, (rad(0.5), rad(1), rad(1.5)), (rad(1), rad(1.5), rad(2))
        ),
    ]
    data = rotation_error_data(rows, ["nominal"])
    assert data.concepts == ("flat", "sms")
    assert data.close[0, 0].tolist() == pytest.approx([1, 2, 3])
    assert data.motion[1, 0, 1] == pytest.approx(1.5)
    assert [name for name, _ in increase_ranking(data)] == ["sms", "flat"]


def test_a_concept_that_held_nothing_ranks_last_without_a_warning():
    import math
    import warnings

    from gripopt.evidence.baselines import BaselineRow
    from gripopt.report.baselines import increase_ranking, rotation_error_data

    nan, rad = math.nan, math.radians
    rows = [
        BaselineRow("flat", 0, 4, 0.0, 0.0, (nan, nan, nan), (nan, nan, nan)),
        BaselineRow("sms", 0, 4, 1.0, 0.9, (rad(1), rad(1), rad(1)), (rad(2), rad(2), rad(2))),
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the bevel gear's baselines printed numpy's warning
        ranking = increase_ranking(rotation_error_data(rows, ["nominal"]))
    assert [name for name, _ in ranking] == ["sms", "flat"]
    assert ranking[0][1] == pytest.approx(1.0) and math.isnan(ranking[1][1])


def test_designs_simulated_on_a_fallback_collision_model_are_flagged(tmp_path, monkeypatch):
    """Every evaluation names its collision model; a run whose designs fell back to the
    triangle-by-triangle sweep of the cavity (here forced: every shadow says it was
    rebuilt) says so in its summary, its report, history.csv and trials.csv."""
    from gripopt.jobs.optimize import optimize
    from gripopt.part_shaped import cavity

    shadow = cavity.shadow
    monkeypatch.setattr(cavity, "shadow", lambda *args: (shadow(*args)[0], True))
    overrides = [
        *FAST,
        "optimizer.method=coordinate",
        "optimizer.n_points=2",
        "optimizer.max_passes=1",
        "sms.grid_points=6",
        "evaluation.n_trials=2",
        "uncertainty.bounds.Rz=0 deg",
        "uncertainty.bounds.Ry=0 deg",
    ]
    run = optimize(TRAPEZOID, out=tmp_path, workers=WorkerOptions(jobs=1), overrides=overrides)
    model = "triangle-sweep"
    simulated = [row for row in run.history if row["collision model"]]
    assert simulated and all(row["collision model"] == model for row in simulated)
    assert (
        f"{len(simulated)} of {len(simulated)} simulated points ran on a fallback "
        f"collision model ({model}" in run.summary()
    )
    with open(run.run_dir / "history.csv", newline="") as file:
        assert {row["collision model"] for row in csv.DictReader(file)} - {""} == {model}
    with open(run.run_dir / "trials.csv", newline="") as file:
        assert {row["collision_model"] for row in csv.DictReader(file)} == {model}
    report = (run.run_dir / "report.html").read_text()
    assert (
        f"{model} (the best design&#x27;s: a fallback, a cavity swept" in report
        or f"{model} (the best design's: a fallback, a cavity swept" in report
    )
    # gripopt evaluate says it too, and its JSON and trials table carry the name.
    from gripopt.jobs.evaluate import evaluate

    result = evaluate(
        TRAPEZOID, run=run.run_dir, workers=WorkerOptions(jobs=1), overrides=overrides
    )
    assert (
        f"note: collision model {model}: the fingers were simulated on a cavity "
        "swept prism by prism" in result.summary()
    )
    assert json.loads(result.json_text())["collision_model"] == model
    assert {row["collision_model"] for row in result.tables()["trials"]} == {model}


def test_a_run_on_exact_pieces_has_no_fallback_note(tmp_path):
    from gripopt.jobs._run_files import fallback_lines

    rows = [{"collision model": model} for model in ("exact", "", "exact")]
    assert fallback_lines(rows) == []
    rows.append({"collision model": "coacd+triangle-sweep"})
    (line,) = fallback_lines(rows)
    assert line.startswith(
        "note: 1 of 3 simulated points ran on a fallback collision model (coacd+triangle-sweep 1;"
    )


def test_the_bevel_gears_fingers_take_the_triangle_sweep_where_it_was_measured():
    """The one fallback of the bundled tasks found by building their fingers: the bevel
    gear's at B = 24.5 mm, t = 0.5 + 10 × 7.5/11 mm = 7.318 mm, where the union of the
    sweep's patch solids keeps 0.27 mm² of ceiling. Its neighbour at t = 7.3 mm does not.
    (Measured with the gear the other way up, its back face on the table, as the task
    had it before it was turned over.)"""
    from gripopt.evaluation.fingers import FingerBuilder

    task = load_task(TASKS / "bevel_gear.yaml", ["grasp.rotation=[0 deg, 0 deg, 0 deg]"])
    fingers = FingerBuilder(task)
    on_grid = task.design.with_values({"B": 0.0245, "t": 0.0005 + 10 * 0.0075 / 11})
    assert fingers.geometry(on_grid).collision_model == "triangle-sweep"
    beside = task.design.with_values({"B": 0.0245, "t": 0.0073})
    assert fingers.geometry(beside).collision_model == "exact"


def abort_when_deep(vertices, faces, max_pieces, threshold):
    """A stand-in decomposition that dies, as CoACD did on some finger bodies, on finger
    bodies deeper than 30 mm along x (the blank's H + t + b), and runs CoACD on the
    others and on the part and its variants (which are not all at x <= 0)."""
    import os

    import numpy as np

    from gripopt.geometry.decomposition import run_coacd

    x = np.asarray(vertices)[:, 0]
    if x.max() <= 1e-9 and np.ptp(x) > 0.03:  # a finger body: all at x <= 0, the face plane
        os.abort()
    return run_coacd(vertices, faces, max_pieces, threshold)


def test_finger_bodies_never_go_to_coacd(tmp_path, monkeypatch):
    """The decomposition that dies on finger bodies (as CoACD did on some) is never
    called for one: every design of the run is simulated on its exact pieces."""
    from gripopt.geometry import part
    from gripopt.jobs.optimize import optimize

    monkeypatch.setenv("GRIPOPT_CACHE", str(tmp_path / "cache"))  # no piece cached before
    monkeypatch.setattr(part, "DECOMPOSITION", "tests.jobs.test_sms_end_to_end:abort_when_deep")
    overrides = [
        *FAST,
        "optimizer.method=coordinate",
        "optimizer.n_points=2",
        "optimizer.max_passes=1",
        "sms.grid_points=6",
        "evaluation.n_trials=2",
        "uncertainty.bounds.Rz=0 deg",
        "uncertainty.bounds.Ry=0 deg",
    ]
    run = optimize(
        TRAPEZOID, out=tmp_path / "out", workers=WorkerOptions(jobs=1), overrides=overrides
    )
    assert run.is_completed
    assert not [row for row in run.history if "aborted" in row["why f = 0"]]
    simulated = [row for row in run.history if row["collision model"]]
    # t = 10 mm makes the body 33.6 mm deep: the stand-in would abort on it
    assert any(float(row["t_mm"]) == 10 for row in simulated)
    assert {row["collision model"] for row in simulated} == {"exact"}


def test_a_part_that_cannot_be_decomposed_is_an_exit_2_naming_its_file(
    tmp_path, monkeypatch, capsys
):
    from gripopt.geometry import part

    monkeypatch.setenv("GRIPOPT_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(part, "DECOMPOSITION", "tests.geometry.test_part:abort_decomposition")
    code = main(["evaluate", str(TRAPEZOID), "--trials", "1", "--jobs", "1"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    # The nominal trapezoid is one convex shell, simulated as it is; its first worn
    # variant is the first mesh that goes to CoACD.
    assert (
        "trapezoid_broken_corner.stl: the part could not be decomposed into convex "
        "pieces: CoACD aborted (its process died of SIGABRT)" in err
    )
