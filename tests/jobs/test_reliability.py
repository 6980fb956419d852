"""Every bad input, path and broken file ends in one clear error: exit 2, the file or the
field named, no traceback, nothing written outside the output directory, bounded time
and memory."""

import copy
import errno
import json
import os
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from gripopt.cli import main
from gripopt.search.store import Store, StoreError
from gripopt.task import MAX_NAME_LENGTH, TaskError, load_task
from tests.conftest import MAGNET, ROOT

# A small run of the magnet task: one free variable, two designs per slice.
TINY = [
    "evaluation.n_trials=2",
    "optimizer.n_points=2",
    "optimizer.max_passes=1",
    "finger.w=2 mm",
    "finger.alpha1=90 deg",
    "finger.alpha2=90 deg",
]


def _sets(overrides):
    return [argument for override in overrides for argument in ("--set", override)]


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _assert_clear_error(code, err, *fragments):
    """Exit 2, one message line, no traceback, each fragment named."""
    assert code == 2, err
    assert "Traceback" not in err
    message = [line for line in err.splitlines() if "error:" in line]
    assert len(message) == 1, err
    for fragment in fragments:
        assert fragment in message[0], f"{fragment!r} not in {message[0]!r}"


def _files_under(directory: Path) -> set[Path]:
    return {p for p in directory.rglob("*")}


# -- 1. names that become paths ----------------------------------------------------------


@pytest.mark.parametrize(
    "name",
    [
        "../escape",
        "../../../tmp/gripopt-escape",
        "a/b",
        "a\\b",
        "..",
        "tab\there",
        "new\nline",
        "x" * (MAX_NAME_LENGTH + 1),
        "🤖" * 70,  # 70 characters, 280 bytes: too long for a file name
    ],
)
def test_a_task_name_that_is_not_a_file_name_is_refused_before_any_work(
    name, magnet_document, write_task, tmp_path, capsys
):
    magnet_document["name"] = name
    path = write_task(magnet_document)
    before = _files_under(tmp_path)
    out = tmp_path / "out"
    code, _, err = _run(capsys, "optimize", path, "--out", out, *_sets(TINY))
    _assert_clear_error(code, err, "name", str(path))
    assert _files_under(tmp_path) == before  # nothing written, not even the output root


def test_a_name_given_with_set_is_checked_the_same_way(tmp_path, capsys):
    code, _, err = _run(capsys, "optimize", MAGNET, "--out", tmp_path, "--set", "name=../up")
    _assert_clear_error(code, err, "name", "path separator")
    assert not (tmp_path.parent / "up").exists()


def test_a_variant_whose_file_name_has_a_control_character_is_refused(
    magnet_document, write_task, tmp_path, capsys
):
    odd = tmp_path / "meshes" / "worn\x01.stl"
    odd.write_bytes((tmp_path / "meshes" / "magnet.stl").read_bytes())
    magnet_document["object"]["variants"] = ["meshes/worn\x01.stl"]
    code, _, err = _run(capsys, "export", write_task(magnet_document), "--out", tmp_path / "o")
    _assert_clear_error(code, err, "object.variants[0]", "control character")


# -- 2. one boundary for every command-line value ------------------------------------------


@pytest.mark.parametrize(
    "argv, named",
    [
        (["evaluate", MAGNET, "--seed", "-1"], "--seed must be in the range [0, 4294967295]"),
        (["evaluate", MAGNET, "--seed", str(2**32)], "--seed must be in the range"),
        (["evaluate", MAGNET, "--trials", "0"], "--trials must be in the range [1, 100000]"),
        (["evaluate", MAGNET, "--trials", "100001"], "--trials must be in the range"),
        (["evaluate", MAGNET, "--jobs", "0"], "--jobs must be in the range [1, inf]"),
        (["replay", MAGNET, "--trial", "1", "--out", "x.gif", "--frames", "0"], "--frames"),
        (["replay", MAGNET, "--trial", "1", "--out", "x.gif", "--frames", "99999"], "--frames"),
        (["replay", MAGNET, "--trial", "-1", "--out", "x.gif"], "--trial must be in the range"),
        (["replay", MAGNET, "--trial", "1", "--out", "x.gif", "--trials", "0"], "--trials"),
        (["replay", MAGNET, "--trial", "999", "--out", "x.gif", "--trials", "3"], "--trial"),
        (["bench", "--trials", "0"], "--trials must be in the range"),
        (["plan", MAGNET, "--top", "0"], "--top must be in the range [1, 1000]"),
        (["plan", MAGNET, "--scale", "-1"], "--scale must be in the range (0, 1e+06]"),
    ],
)
def test_a_command_line_value_out_of_its_range_is_refused(argv, named, tmp_path, capsys):
    os.chdir(tmp_path)  # any file a bad command would write lands here, and it must not
    code, _, err = _run(capsys, *argv)
    _assert_clear_error(code, err, named)
    assert list(tmp_path.iterdir()) == []


def test_jobs_above_the_maximum_are_capped_and_the_cap_is_said():
    from gripopt.evaluation.parallel import max_jobs
    from gripopt.jobs._base import GripoptWarning
    from gripopt.jobs._workers import WorkerOptions

    with pytest.warns(GripoptWarning, match=f"using {max_jobs()}"):
        assert WorkerOptions(jobs=10**6).executor().n_jobs == max_jobs()
    assert WorkerOptions(jobs=1).executor().n_jobs == 1


@pytest.mark.parametrize(
    "options, named",
    [
        (dict(jobs=0), "--jobs must be in the range [1, inf]; got 0"),
        (dict(backend="spark"), "unknown backend 'spark'; accepted: loky, dask"),
    ],
)
def test_worker_options_are_checked_when_made(options, named):
    from gripopt import GripoptError
    from gripopt.jobs._workers import WorkerOptions

    with pytest.raises(GripoptError) as raised:
        WorkerOptions(**options)
    assert named in str(raised.value)


SWEEP = ["sweep", MAGNET, "--axes", "y,Rx"]


@pytest.mark.parametrize(
    "extra, named",
    [
        (["--range", "Rx=3mm"], "--range Rx"),  # a length for an angle axis
        (["--range", "y=5deg"], "--range y"),  # an angle for a length axis
        (["--range", "z=1mm"], "z is not swept"),
        (["--range", "q=1mm"], "unknown axis 'q'"),
        (["--axes", "y", "--range", "5deg"], "applies to no swept axis"),
        (["--step", "1 kg"], "applies to no swept axis"),
        (["--range", "y=20mm", "--step", "y=0.0001mm"], "needs 400013 trials"),
        (["--range", "y=1e30mm", "--step", "y=1mm"], "more than the 100000 accepted"),
    ],
)
def test_a_sweep_range_or_step_that_does_not_fit_is_an_error(extra, named, tmp_path, capsys):
    code, _, err = _run(capsys, *SWEEP, *extra, "--out", tmp_path / "sweep")
    _assert_clear_error(code, err, named)
    assert not (tmp_path / "sweep").exists()


def test_the_sweep_trial_count_is_the_size_of_the_trial_set():
    from gripopt.evidence import sweeps as evidence
    from gripopt.evidence.sweep_sets import sweep_trial_set

    ranges, steps = {"y": 2e-3, "Rx": 0.1}, {"y": 0.5e-3, "Rx": 0.03}
    trials = sweep_trial_set(["y", "Rx"], ranges, steps, n_variants=2)
    assert evidence.sweep_trial_count(ranges, steps, 2) == len(trials)


@pytest.mark.parametrize(
    "design, named",
    [
        ("d=1mm,d=2mm", "'d' is given twice"),
        ("d=1mm,w=2mm,w=2mm", "'w' is given twice"),
        ("d=1kg", "--design d"),
        ("dd=1mm", "did you mean 'd'"),
    ],
)
def test_a_bad_design_argument_is_refused(design, named, tmp_path, capsys):
    code, _, err = _run(capsys, "export", MAGNET, "--out", tmp_path / "o", "--design", design)
    _assert_clear_error(code, err, named)


def test_a_bad_cutout_argument_of_baselines_names_its_option(tmp_path, capsys):
    argv = ["baselines", MAGNET, "--out", tmp_path / "b", "--cutout", "d=1mm,d=2mm"]
    code, _, err = _run(capsys, *argv)
    _assert_clear_error(code, err, "--cutout", "'d' is given twice")


@pytest.mark.parametrize(
    "content, named",
    [
        ("finger: [1 mm, 2 mm]\n", "finger must be a mapping"),
        ("finger: cutout\n", "finger must be a mapping"),
        ("finger:\n", "finger must be a mapping"),
        ("[1, 2]\n", "must be a mapping"),
        ("finger:\n  d: 1 mm\n  d: 2 mm\n", "given twice, at line 2 and at line 3"),
    ],
)
def test_a_design_file_that_is_not_a_finger_mapping_is_refused(content, named, tmp_path, capsys):
    design = tmp_path / "best.yaml"
    design.write_text(content)
    code, _, err = _run(capsys, "export", MAGNET, "--out", tmp_path / "o", "--design", design)
    _assert_clear_error(code, err, str(design), named)


# -- 3. every file read or written is checked up front -----------------------------------


@pytest.fixture
def bad_inputs(tmp_path):
    """Input paths that are not readable text files, by what is wrong with them."""
    (tmp_path / "a_directory").mkdir()
    (tmp_path / "latin1.csv").write_bytes("offset,unit\n1,\xb5m\n".encode("latin-1"))
    (tmp_path / "binary.csv").write_bytes(b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR")
    (tmp_path / "huge.csv").write_bytes(b"#" * (10 * 2**20 + 1))
    os.mkfifo(tmp_path / "a_fifo")
    return {
        "missing": (tmp_path / "missing.csv", "not found"),
        "directory": (tmp_path / "a_directory", "is a directory"),
        "not UTF-8": (tmp_path / "latin1.csv", "not UTF-8"),
        "binary": (tmp_path / "binary.csv", "binary file"),
        "too large": (tmp_path / "huge.csv", "larger than 10 MB"),
        "FIFO": (tmp_path / "a_fifo", "not a regular file"),
        "device": (Path("/dev/zero"), "not a regular file"),
    }


KINDS = ["missing", "directory", "not UTF-8", "binary", "too large", "FIFO", "device"]


@pytest.mark.parametrize("kind", KINDS)
def test_a_task_file_that_is_not_a_readable_text_file_is_refused_without_hanging(
    kind, bad_inputs, tmp_path
):
    path, named = bad_inputs[kind]
    # a subprocess with a timeout and a CPU limit: a FIFO or /dev/zero must not hang it
    result = subprocess.run(
        [sys.executable, "-m", "gripopt.cli", "export", str(path), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=_limits(cpu_seconds=30, memory_bytes=None),
    )
    _assert_clear_error(result.returncode, result.stderr, str(path), named)


@pytest.mark.parametrize("kind", KINDS)
def test_a_real_trials_file_that_is_not_a_readable_text_file_is_refused(
    kind, bad_inputs, tmp_path, capsys
):
    path, named = bad_inputs[kind]
    code, _, err = _run(capsys, "compare", MAGNET, "--real", path, "--out", tmp_path / "c")
    _assert_clear_error(code, err, str(path), named)
    assert not (tmp_path / "c").exists()


def _output_blockers(tmp_path):
    (tmp_path / "a_directory").mkdir()
    (tmp_path / "a_file").write_text("")
    return [
        (tmp_path / "a_directory", "is a directory"),
        (tmp_path / "a_file" / "eval.json", "is a file, not a directory"),
    ]


@pytest.mark.parametrize("flag", ["--json", "--trials-csv"])
@pytest.mark.parametrize("which", [0, 1])
def test_an_unwritable_evaluate_output_is_refused_before_simulating(
    flag, which, tmp_path, capsys, monkeypatch
):
    path, named = _output_blockers(tmp_path)[which]
    from gripopt.evaluation import evaluator as evaluate

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated before checking the output file")

    monkeypatch.setattr(evaluate.Evaluator, "evaluate", no_simulation)
    code, _, err = _run(capsys, "evaluate", MAGNET, "--trials", "1", flag, path)
    _assert_clear_error(code, err, flag, named)


@pytest.mark.parametrize("which", [0, 1])
@pytest.mark.parametrize("flag", ["--out", "--plot"])
def test_an_unwritable_plan_output_is_refused(flag, which, tmp_path, capsys):
    path, named = _output_blockers(tmp_path)[which]
    code, _, err = _run(capsys, "plan", MAGNET, flag, path)
    _assert_clear_error(code, err, flag, named)


def test_an_unwritable_replay_output_is_refused(tmp_path, capsys):
    (tmp_path / "trial.gif").mkdir()
    code, _, err = _run(capsys, "replay", MAGNET, "--trial", "1", "--out", tmp_path / "trial.gif")
    _assert_clear_error(code, err, "--out", "is a directory")


def _disk_full(path, *args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device", str(path))


def test_evaluate_keeps_its_result_when_the_write_fails_after_the_work(
    tmp_path, capsys, monkeypatch
):
    from gripopt.jobs import _base

    monkeypatch.setattr(_base, "write_text_atomic", _disk_full)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    target = tmp_path / "eval.json"
    argv = ["evaluate", MAGNET, "--trials", "1", "--jobs", "1", "--json", target]
    code, _, err = _run(capsys, *argv)
    _assert_clear_error(code, err, str(target), "No space left on device", "kept in")
    kept = Path(err.split("kept in ")[1].split(";")[0])
    assert kept.parent == tmp_path
    assert json.loads(kept.read_text())["n_trials"] == 1


def test_a_sweep_whose_files_cannot_be_written_says_the_trials_are_in_the_store(
    tmp_path, capsys, monkeypatch
):
    from gripopt.jobs import sweep as evidence

    monkeypatch.setattr(evidence, "write_text_atomic", _disk_full)
    argv = ["sweep", MAGNET, "--axes", "y", "--range", "1mm", "--step", "1mm", "--jobs", "1"]
    argv += ["--out", tmp_path / "sweep", "--store", tmp_path]
    code, _, err = _run(capsys, *argv)
    _assert_clear_error(code, err, "No space left on device", str(tmp_path / "gripopt.sqlite"))
    assert "nothing is simulated again" in err
    with Store(tmp_path) as store:
        assert store.n_evaluations() == 1  # the work is kept
    monkeypatch.undo()
    code, out, _ = _run(capsys, *argv)
    assert code == 0 and "(0 simulated, the rest from the store)" in out


def test_an_optimization_whose_files_cannot_be_written_says_how_to_rebuild_them(
    tmp_path, capsys, monkeypatch
):
    from gripopt.jobs import _run_files as runs

    real_write = runs.write_text_atomic

    def full_after_the_task_file(path, text):
        if Path(path).name != "task.resolved.yaml":
            _disk_full(path)
        return real_write(path, text)

    monkeypatch.setattr(runs, "write_text_atomic", full_after_the_task_file)
    code, _, err = _run(capsys, "optimize", MAGNET, "--out", tmp_path, "--jobs", "1", *_sets(TINY))
    _assert_clear_error(code, err, "is complete in the store", "gripopt report")
    assert ".tmp" not in err
    with Store(tmp_path) as store:
        (run,) = store.runs()
    assert run["status"] == "completed"
    monkeypatch.undo()
    code, out, _ = _run(capsys, "report", run["run_dir"])
    assert code == 0 and (Path(run["run_dir"]) / "best.yaml").is_file()


def test_temporary_file_names_do_not_leak_into_messages(tmp_path, monkeypatch):
    from gripopt.common import files

    def refuse(source, target):
        raise PermissionError(errno.EACCES, "Permission denied", source)

    monkeypatch.setattr(files.os, "replace", refuse)
    target = tmp_path / "result.json"
    with pytest.raises(OSError) as raised:
        files.write_text_atomic(target, "{}")
    assert raised.value.filename == str(target)
    assert ".tmp" not in str(raised.value)
    assert list(tmp_path.iterdir()) == []  # the temporary file is gone too


# -- 4. YAML hardening -------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, lines",
    [
        ("name: a\ngripper:\n  stroke: 20 mm\nname: b\n", ("'name'", "line 1", "line 4")),
        ("gripper:\n  stroke: 20 mm\nobject: {}\ngripper:\n  max_force: 5 N\n", ("line 4",)),
        ("gripper:\n  stroke: 20 mm\n  max_force: 5 N\n  stroke: 30 mm\n", ("gripper.stroke",)),
        ("finger:\n  d: {min: 0 mm, max: 1 mm, min: 2 mm}\n", ("finger.d.min",)),
    ],
)
def test_a_key_or_section_given_twice_is_an_error_with_both_lines(text, lines, tmp_path):
    path = tmp_path / "task.yaml"
    path.write_text(text)
    with pytest.raises(TaskError) as raised:
        load_task(path)
    assert "given twice" in str(raised.value) and str(path) in str(raised.value)
    for fragment in lines:
        assert fragment in str(raised.value)


def test_set_with_a_mapping_merges_into_the_section_like_the_file(tmp_path):
    task = load_task(MAGNET, ["gripper={max_force: 5 N}", "evaluation={seed: 7}"])
    file_task = load_task(MAGNET)
    assert task.gripper.max_force == 5.0
    assert task.gripper.stroke == file_task.gripper.stroke == pytest.approx(0.024)
    assert task.evaluation.seed == 7
    assert task.evaluation.n_trials == file_task.evaluation.n_trials
    assert task.uncertainty.bounds == file_task.uncertainty.bounds
    nested = load_task(MAGNET, ["uncertainty={bounds: {y: 1 mm}}"])
    assert nested.uncertainty.bounds.y == pytest.approx(1e-3)
    assert nested.uncertainty.bounds.x == file_task.uncertainty.bounds.x  # kept


@pytest.mark.parametrize(
    "override, named",
    [
        ("gripperr.stroke=1", "did you mean 'gripper'?"),
        ("nosuchsection.x=1", "(accepted: name, object, gripper"),
        ("name.x=1", "'name' is a field, not a section"),
        ("gripper.strok=1", "did you mean 'stroke'?"),
    ],
)
def test_set_with_an_unknown_section_lists_the_accepted_ones(override, named, capsys, tmp_path):
    code, _, err = _run(capsys, "export", MAGNET, "--out", tmp_path / "o", "--set", override)
    _assert_clear_error(code, err, named)
    assert "(accepted: )" not in err


def _limits(cpu_seconds, memory_bytes):
    """A ``preexec_fn`` setting resource limits in the child process."""

    def apply():
        import resource

        resource.setrlimit(resource.RLIMIT_CPU, (cpu_seconds, cpu_seconds))
        if memory_bytes is not None:
            resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))

    return apply


LAUGHS = "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 9) + "]\n"
    for i in range(9)
)
LAUGHS = 'a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]\n' + LAUGHS


@pytest.mark.parametrize(
    "where",
    ["name: *j", "object:\n  mesh: *j", "gripper:\n  max_force: *j", "unknown_key: *j"],
)
def test_a_billion_laughs_is_refused_fast_and_within_memory(where, tmp_path):
    path = tmp_path / "laughs.yaml"
    path.write_text(LAUGHS + where + "\n")
    script = textwrap.dedent(
        f"""
        import resource, sys, time, tracemalloc
        from gripopt.task import TaskError, load_task
        tracemalloc.start()
        start = time.perf_counter()
        try:
            load_task({str(path)!r})
        except TaskError as error:
            message = str(error)
        else:
            sys.exit("loaded")
        elapsed = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1]
        print(elapsed, peak, len(message))
        """
    )
    # 1 GB of address space and 20 s of CPU: an expansion would hit these, not the machine
    result = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=_limits(cpu_seconds=20, memory_bytes=2**30),
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    assert result.returncode == 0, result.stderr
    elapsed, peak, message_length = (float(v) for v in result.stdout.split())
    assert elapsed < 0.5
    assert peak < 100e6
    assert message_length < 400


@pytest.mark.parametrize(
    "text, named",
    [
        ("a: " + "[" * 5000 + "]" * 5000 + "\n", "nesting deeper than 50"),
        ("a: " + "{b: " * 3000 + "1" + "}" * 3000 + "\n", "nesting deeper than 50"),
        ("a: &x [*x]\n", "refers to itself"),
        (  # each level nests the previous one 40 deep: 200 levels expanded
            "".join(
                f"l{i}: &l{i} " + "[" * 40 + (f"*l{i - 1}" if i else "1") + "]" * 40 + "\n"
                for i in range(5)
            ),
            "aliases nest values inside one another",
        ),
        ("evaluation:\n  seed: " + "9" * 5000 + "\n", "cannot be read"),
        ("name: [unclosed\n", "YAML syntax error at line 2"),
        ("when: 2001-13-45\n", "cannot be read"),
    ],
)
def test_deep_recursive_or_unreadable_yaml_is_a_task_error(text, named, tmp_path):
    path = tmp_path / "task.yaml"
    path.write_text(text)
    with pytest.raises(TaskError) as raised:
        load_task(path)
    assert named in str(raised.value) and str(path) in str(raised.value)


@pytest.mark.parametrize(
    "field, value",
    [
        ("gripper.max_force", "9" * 100_000 + " N"),
        ("name", "n" * 100_000),
        ("finger.family", "f" * 100_000),
        ("evaluation.seed", list(range(5_000))),
        ("object.units", {f"k{i}": i for i in range(5_000)}),
    ],
)
def test_error_messages_quote_at_most_about_200_characters_of_a_value(
    field, value, magnet_document, write_task
):
    section, _, key = field.rpartition(".")
    (magnet_document[section] if section else magnet_document)[key] = value
    with pytest.raises(TaskError) as raised:
        load_task(write_task(magnet_document))
    assert field.split(".")[-1] in str(raised.value)
    assert len(str(raised.value)) < 200 + 300  # the value, the path and the explanation


# -- 5. URDF and mesh input for plan -----------------------------------------------------


def _urdf(geometry: str) -> str:
    collision = f"<collision><geometry>{geometry}</geometry></collision>"
    return f'<robot name="r"><link name="a">{collision}</link></robot>'


@pytest.mark.parametrize(
    "name, content, named",
    [
        ("malformed.urdf", _urdf('<box size="0.01 0.01 0.01"/>')[:-8], "not well-formed XML"),
        ("nosize.urdf", _urdf("<box/>"), "<box size=...> must be 3 number(s)"),
        ("badsize.urdf", _urdf('<box size="a b c"/>'), "<box size=...> must be 3 number(s)"),
        ("noradius.urdf", _urdf('<cylinder length="0.01"/>'), "<cylinder radius=...>"),
        ("missingmesh.urdf", _urdf('<mesh filename="gone.stl"/>'), "gone.stl' does not exist"),
        ("dirmesh.urdf", _urdf('<mesh filename="meshdir"/>'), "is a directory"),
        (
            "entities.urdf",
            '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
            '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>' + _urdf("<box size='&b;'/>"),
            "declares a DTD or entities",
        ),
        ("text.stl", "this is not a mesh\n", "text.stl"),
        ("garbage.stl", "solid x\n facet normal 0 0 nan\n", "garbage.stl"),
        ("empty.obj", "", "empty.obj"),
    ],
)
def test_a_bad_urdf_or_mesh_for_plan_is_one_line_naming_the_file(
    name, content, named, tmp_path, capsys
):
    (tmp_path / "meshdir").mkdir()
    path = tmp_path / name
    path.write_text(content)
    code, _, err = _run(capsys, "plan", path)
    _assert_clear_error(code, err, named)
    assert name.split(".")[0] in err


def test_a_one_triangle_mesh_for_plan_is_a_clear_error_without_networkx(tmp_path, capsys):
    path = tmp_path / "triangle.stl"
    trimesh.Trimesh([[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0]], [[0, 1, 2]]).export(path)
    code, _, err = _run(capsys, "plan", path)
    _assert_clear_error(code, err, "triangle.stl", "has 1 triangle(s)")
    assert "networkx" not in err


def test_a_flat_mesh_for_plan_is_a_clear_error(tmp_path, capsys):
    path = tmp_path / "sheet.stl"
    box = trimesh.creation.box([0.02, 0.02, 0.02])
    flat = box.vertices.copy()
    flat[:, 2] = 0.0
    trimesh.Trimesh(flat, box.faces, process=False).export(path)
    code, _, err = _run(capsys, "plan", path)
    _assert_clear_error(code, err, "sheet.stl")


def test_a_mesh_path_that_is_a_directory_says_so(magnet_document, write_task, tmp_path, capsys):
    (tmp_path / "meshes" / "folder.stl").mkdir()
    magnet_document["object"]["mesh"] = "meshes/folder.stl"
    code, _, err = _run(capsys, "export", write_task(magnet_document), "--out", tmp_path / "o")
    _assert_clear_error(code, err, "object.mesh", "folder.stl", "is a directory")


# -- 6. the store ------------------------------------------------------------------------


def _damage_pages(path: Path) -> None:
    data = bytearray(path.read_bytes())
    for offset in range(4096 + 100, len(data), 997):  # every page after the first
        data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


@pytest.fixture
def store_with_a_run(tmp_path):
    with Store(tmp_path) as store:
        store.put_evaluation("k" * 64, {"objective": 0.5}, [{"status": "success"}] * 50)
        store.create_run("20260101T000000Z-abc", "magnet", "coordinate", {"a": 1}, str(tmp_path))
    for suffix in ("-wal", "-shm"):
        Path(str(tmp_path / "gripopt.sqlite") + suffix).unlink(missing_ok=True)
    return tmp_path / "gripopt.sqlite"


@pytest.mark.parametrize("damage", ["pages", "header", "truncated", "settings JSON", "best JSON"])
@pytest.mark.parametrize("command", ["runs", "optimize"])
def test_a_damaged_store_is_reported_with_its_path_and_the_remedy(
    damage, command, store_with_a_run, capsys
):
    path = store_with_a_run
    if damage == "pages":
        _damage_pages(path)
    elif damage == "header":
        path.write_bytes(b"garbage!" * 4 + path.read_bytes()[32:])
    elif damage == "truncated":
        path.write_bytes(path.read_bytes()[: 4096 + 1000])
    else:
        column = damage.split()[0]
        with sqlite3.connect(path) as connection:
            connection.execute(f"UPDATE runs SET {column} = '{{not json'")
        connection.close()
    root = path.parent
    if command == "runs":
        code, _, err = _run(capsys, "runs", "--out", root)
    else:  # --resume lists the runs, so a damaged run row is read too
        argv = ["optimize", MAGNET, "--out", root, "--jobs", "1", "--resume", *_sets(TINY)]
        code, _, err = _run(capsys, *argv)
    _assert_clear_error(code, err, str(path), "damaged", "Move it aside")
    if damage.endswith("JSON"):
        assert "is not valid JSON" in err and "run 20260101T000000Z-abc" in err


def test_a_damaged_evaluation_row_stops_the_optimization_that_reads_it(tmp_path, capsys):
    argv = ["optimize", MAGNET, "--out", tmp_path, "--jobs", "1", *_sets(TINY)]
    assert _run(capsys, *argv)[0] == 0
    with sqlite3.connect(tmp_path / "gripopt.sqlite") as connection:
        connection.execute("UPDATE evaluations SET document = substr(document, 1, 20)")
    connection.close()
    code, _, err = _run(capsys, *argv)  # the same designs: their evaluations are read
    _assert_clear_error(code, err, str(tmp_path / "gripopt.sqlite"), "is not valid JSON")
    assert "Move it aside" in err


def test_quick_check_runs_when_a_store_is_opened(store_with_a_run):
    _damage_pages(store_with_a_run)
    with pytest.raises(StoreError, match="quick_check|malformed|not a database"):
        Store(store_with_a_run)


def test_two_runs_started_in_the_same_second_get_their_own_ids(tmp_path):
    with Store(tmp_path) as store:
        ids = [
            store.create_run("20260101T000000Z-abc", "magnet", "coordinate", {}, str(tmp_path))
            for _ in range(3)
        ]
        assert ids == ["20260101T000000Z-abc", "20260101T000000Z-abc-2", "20260101T000000Z-abc-3"]
        assert len({r["run_dir"] for r in store.runs()}) == 3


def test_two_optimizations_in_the_same_second_do_not_share_a_run(tmp_path, monkeypatch, capsys):
    from gripopt.search import run as runs

    monkeypatch.setattr(runs, "new_run_id", lambda task, settings: "20260101T000000Z-same")
    for _ in range(2):
        code, _, err = _run(
            capsys, "optimize", MAGNET, "--out", tmp_path, "--jobs", "1", *_sets(TINY)
        )
        assert code == 0, err
    with Store(tmp_path) as store:
        first, second = store.runs()
        assert (first["run_id"], second["run_id"]) == (
            "20260101T000000Z-same",
            "20260101T000000Z-same-2",
        )
        assert first["status"] == second["status"] == "completed"
        assert len(store.run_points(first["run_id"])) == len(store.run_points(second["run_id"]))


# -- the fuzz test: load_task loads or raises TaskError, nothing else ---------------------


def _mutations(rng: np.random.Generator):
    """Ways to break one field of a task document."""
    junk = [
        None,
        True,
        -1,
        0,
        1e30,
        -1e30,
        "nan mm",
        "1e999 N",
        "12 parsecs",
        "",
        " ",
        "∞",
        [],
        [1, 2],
        {},
        {"min": "1 kg", "max": []},
        {"x": {"y": {"z": 1}}},
        "5 N",
        "5 mm",
        "90 deg",
        "0.1 MPa",
        "20 g",
        2**70,
        "\x00\x01",
        "../../etc",
    ]

    def deep(value):
        for _ in range(int(rng.integers(40, 70))):
            value = [value]
        return value

    return junk, deep


def _fields(document, prefix=()):
    for key, value in document.items():
        yield (*prefix, key)
        if isinstance(value, dict):
            yield from _fields(value, (*prefix, key))


def _mutate(document: dict, rng: np.random.Generator) -> dict:
    document = copy.deepcopy(document)
    junk, deep = _mutations(rng)
    for _ in range(int(rng.integers(1, 4))):
        fields = list(_fields(document))
        if not fields:
            break
        field = fields[int(rng.integers(len(fields)))]
        parent = document
        for key in field[:-1]:
            parent = parent[key]
        action = rng.integers(5)
        if action == 0:
            del parent[field[-1]]  # random deletion
        elif action == 1:
            parent[field[-1]] = junk[int(rng.integers(len(junk)))]  # type swap
        elif action == 2 and isinstance(parent[field[-1]], str):
            value = parent[field[-1]]  # unit swap
            units = ["mm", "deg", "N", "g", "MPa", "s", "mm/s", "kg", "rad", "m/s^2"]
            parent[field[-1]] = value.split(" ")[0] + " " + units[int(rng.integers(len(units)))]
        elif action == 3:
            parent[field[-1]] = float(rng.choice([-1, 1]) * 10.0 ** rng.integers(-30, 30))
        else:
            parent[field[-1]] = deep(parent[field[-1]])  # deep nesting
    return document


def test_fuzzed_task_documents_load_or_raise_a_task_error_only(magnet_document, write_task):
    rng = np.random.default_rng(11)
    outcomes = {"loaded": 0, "refused": 0}
    for index in range(240):
        document = _mutate(magnet_document, rng)
        text = yaml.safe_dump(document, sort_keys=False, allow_unicode=True)
        if index % 6 == 5:  # and some damage to the text itself
            cut = int(rng.integers(len(text)))
            text = text[:cut] + rng.choice(["\t", ": :", "&a", "*b", "- [", "{", "'"]) + text[cut:]
        path = write_task({}, f"fuzz{index}.yaml")
        path.write_text(text)
        try:
            load_task(path)
        except TaskError as error:
            assert str(path) in str(error) or "--set" in str(error)
            outcomes["refused"] += 1
        else:
            outcomes["loaded"] += 1
    assert outcomes["refused"] >= 120  # the mutations mostly break the task ...
    assert outcomes["loaded"] >= 5  # ... and some are harmless, so both paths are covered


def test_the_bundled_tasks_still_load():
    for path in sorted((ROOT / "tasks").glob("*.yaml")):
        assert load_task(path).name
