"""The command line as a user meets it: help, export."""

import subprocess
import sys

import numpy as np
import pytest
import trimesh

from gripopt.cli import build_parser, main
from tests.conftest import MAGNET

SUBCOMMANDS = (
    "optimize",
    "evaluate",
    "export",
    "replay",
    "sweep",
    "compare",
    "measure",
    "bench",
    "runs",
    "report",
)


def test_help_lists_every_subcommand_with_a_description():
    result = subprocess.run(
        [sys.executable, "-m", "gripopt.cli", "--help"], capture_output=True, text=True, check=True
    )
    for name in SUBCOMMANDS:
        line = next((ln for ln in result.stdout.splitlines() if ln.split()[:1] == [name]), None)
        assert line is not None, f"{name} missing from --help"
        assert len(line.split()) > 2, f"{name} has no description"
    assert "example" in result.stdout


def test_every_subcommand_help_has_an_example():
    parser = build_parser()
    subparsers = next(a for a in parser._actions if a.dest == "command")
    for name, subparser in subparsers.choices.items():
        assert "example" in (subparser.epilog or ""), name


def test_every_option_of_a_declared_command_reaches_its_job():
    """A :class:`~gripopt.cli._job.Job` passes its job the options by name: an option
    without a keyword of that name (a job's keyword renamed) would be dropped unseen."""
    import inspect

    from gripopt.cli._job import SHARED_DESTS, Job

    subparsers = next(a for a in build_parser()._actions if a.dest == "command")
    for name, subparser in subparsers.choices.items():
        job = subparser.get_default("run")
        if not isinstance(job, Job):
            continue  # a command of its own (optimize, crosscheck, bench)
        # the CLI names its jobs as strings: only jobs, as the layers allow
        assert job.target.startswith("gripopt.jobs."), (name, job.target)
        parameters = set(inspect.signature(job.load()).parameters)
        dests = {**SHARED_DESTS, **job.dests}
        assert set(job.dests) <= parameters, name
        taken = {dests.get(p, p) for p in parameters} | set(job.positional)
        if "workers" in parameters:
            taken |= {"jobs", "backend", "scheduler"}
        options = {a.dest for a in subparser._actions if a.dest != "help"}
        assert options <= taken, (name, options - taken)


def test_export_writes_watertight_fingers_and_a_urdf_pybullet_loads(tmp_path, capsys):
    import pybullet

    out = tmp_path / "fingers"
    assert main(["export", str(MAGNET), "--out", str(out), "--design", "d=1mm,w=2.4mm"]) == 0
    printed = capsys.readouterr().out
    assert "volume" in printed and "cm^3" in printed
    for side in ("left", "right"):
        mesh = trimesh.load(out / f"{side}.stl")
        assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(out / "gripper.urdf"), physicsClientId=client)
        joints = [
            pybullet.getJointInfo(body, j, physicsClientId=client)
            for j in range(pybullet.getNumJoints(body, physicsClientId=client))
        ]
        assert sum(j[2] == pybullet.JOINT_PRISMATIC for j in joints) == 2
    finally:
        pybullet.disconnect(client)


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "optimize" in capsys.readouterr().out


def test_replay_writes_an_animated_gif(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "trial.gif"
    assert (
        main(
            [
                "replay",
                str(MAGNET),
                "--trial",
                "1",
                "--trials",
                "2",
                "--frames",
                "6",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    # The status is the class evaluate gives the trial (against its reference), not the
    # simulator's "held"; the frame count said is the count written.
    status = printed.split("status ", 1)[1].split(",", 1)[0]
    assert status in ("success", "misaligned", "failure", "interference", "invalid")
    stated = int(printed.split(" frames)")[0].rsplit("(", 1)[1])
    with Image.open(out) as image:
        assert image.format == "GIF" and image.n_frames == stated > 1
        # every frame carries its caption band: trial, class, time, phase
        image.seek(0)
        top = np.asarray(image.convert("RGB"))[:14]
        assert (top == 255).mean() > 0.5 and (top < 128).any()


def test_replay_of_a_trial_outside_the_set_is_a_clear_error(tmp_path, capsys):
    code = main(
        ["replay", str(MAGNET), "--trial", "99", "--trials", "2", "--out", str(tmp_path / "t.gif")]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "--trial must be in 0 … 2" in err and "Traceback" not in err


def test_public_names_are_importable_from_the_package():
    import gripopt

    for name in gripopt.__all__:
        assert getattr(gripopt, name) is not None


def test_evaluate_writes_json_and_one_csv_row_per_trial(tmp_path, capsys):
    import csv
    import json

    document, table = tmp_path / "e.json", tmp_path / "trials.csv"
    code = main(
        [
            "evaluate",
            str(MAGNET),
            "--trials",
            "3",
            "--jobs",
            "1",
            "--json",
            str(document),
            "--trials-csv",
            str(table),
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "objective f" in printed and "95% interval" in printed
    rows = list(csv.DictReader(table.open()))
    trials = json.loads(document.read_text())["trials"]
    assert len(rows) == len(trials) == 4  # 3 perturbed + the reference
    assert rows[0]["is_reference"] == "1" and {r["status"] for r in rows} <= {
        "success",
        "misaligned",
        "failure",
        "interference",
        "invalid",
    }
    assert [float(r["z_m"]) for r in rows] == [t["delta"]["z"] for t in trials]


@pytest.mark.parametrize(("units", "per_metre"), [("mm", 1e3), ("m", 1.0)])
def test_stls_are_written_in_the_unit_slicers_read(tmp_path, units, per_metre):
    """A slicer reads STL numbers as mm: the written finger's extents are its dimensions
    (20 x 25 x 100 mm for the magnet task's flat-faced blank), the URDF stays in SI and
    scales the mesh back."""
    import pybullet

    out = tmp_path / "fingers"
    args = ["export", str(MAGNET), "--out", str(out), "--design", "d=1mm,w=2.4mm"]
    assert main(args + ["--units", units]) == 0
    mesh = trimesh.load(out / "left.stl")
    np.testing.assert_allclose(
        sorted(mesh.extents), sorted(np.array([0.02, 0.025, 0.1]) * per_metre), rtol=1e-6
    )  # float32
    urdf = (out / "gripper.urdf").read_text()
    scale = f"{1 / per_metre:.9g}"
    assert f'scale="{scale} {scale} {scale}"' in urdf
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(out / "gripper.urdf"), physicsClientId=client)
        low, high = pybullet.getAABB(body, 1, physicsClientId=client)  # the left finger
        # metres (the AABB adds a few mm of collision margin): not 100 m, not 0.1 mm
        assert max(np.subtract(high, low)) == pytest.approx(0.1, abs=0.01)
    finally:
        pybullet.disconnect(client)


def test_progress_without_a_terminal_is_one_line_per_slice(tmp_path, capsys):
    """stderr is no terminal under pytest: instead of a silent bar, one line per slice
    (evaluations done, trials, best f, elapsed time, time left)."""
    sets = [
        "evaluation.n_trials=2",
        "optimizer.method=coordinate",
        "optimizer.n_points=2",
        "optimizer.max_passes=1",
    ]
    args = ["optimize", str(MAGNET), "--out", str(tmp_path), "--jobs", "1"]
    assert main(args + [a for o in sets for a in ("--set", o)]) == 0
    lines = [
        line for line in capsys.readouterr().err.splitlines() if line.startswith("evaluations: ")
    ]
    # the start, then one slice of each of d, w, alpha1, alpha2 (B is fixed)
    assert len(lines) == 5
    assert lines[0].startswith("evaluations: 1/9 after coordinate start, 3 trials, best f ")
    assert lines[-1].startswith("evaluations: 9/9 after coordinate pass 1 alpha2, ")
    assert "about" in lines[1] and " s left" in lines[1]


def test_a_slice_line_is_dated_by_the_slice_not_by_the_next_one(monkeypatch, capsys):
    """A slice's line is printed when the next slice's first point comes, after that
    slice's trials; its time is the moment its own last point came."""
    import time
    from types import SimpleNamespace

    from gripopt.cli.optimize import _SearchProgress

    now = [0.0]
    monkeypatch.setattr(time, "perf_counter", lambda: now[0])
    display = _SearchProgress()
    display.is_terminal = False
    display("evaluations", 0, 4)  # the bar starts at 0 s
    now[0] = 3.0
    display.point(SimpleNamespace(stage="coordinate start", objective=0.5), 3)
    display("evaluations", 1, 4)
    now[0] = 10.0  # the next slice's trials took 7 s
    display.point(SimpleNamespace(stage="coordinate pass 1 d", objective=0.6), 9)
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("evaluations: 1/4 after coordinate start, 3 trials, best f 0.500, 3 s")


def test_the_best_f_in_progress_is_that_of_the_most_trials_seen(capsys):
    """A screen on 5 trials scores some designs above anything on the whole set: the line
    shows the best of the highest fidelity so far, named with its trials."""
    from types import SimpleNamespace

    from gripopt.cli.optimize import _SearchProgress

    display = _SearchProgress()
    display.is_terminal = False
    display("evaluations", 0, 3)
    for stage, f, n_trials in (
        ("screen 5 trials", 0.79, 5),
        ("race 10 trials", 0.70, 10),
        ("race 40 trials", 0.60, None),
    ):
        display.point(SimpleNamespace(stage=stage, objective=f, n_trials=n_trials), 0)
    display.finish()
    lines = capsys.readouterr().err.splitlines()
    assert [line.split("best f ")[1].split(",")[0] for line in lines] == [
        "0.790 on 5 trials",
        "0.700 on 10 trials",
        "0.600",
    ]


def test_a_long_batch_without_a_terminal_says_its_trials_every_10_s(monkeypatch, capsys):
    """A part-shaped task's first batch can take minutes before its first point: the
    trials simulated are said every 10 s, and not more often."""
    import time

    from gripopt.cli.optimize import _SearchProgress

    now = [0.0]
    monkeypatch.setattr(time, "perf_counter", lambda: now[0])
    display = _SearchProgress()
    display.is_terminal = False
    for second in range(1, 26):  # a chunk of 4 trials each second
        now[0] = float(second)
        display.trials(4)
    assert capsys.readouterr().err.splitlines() == [
        "trials: 40 simulated, 10 s",
        "trials: 80 simulated, 20 s",
    ]
