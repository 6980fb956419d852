"""The README and every --help example work as written."""

import re
import shlex
from pathlib import Path

import pytest

from gripopt.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]

# The README's command table names its arguments; these are the bundled files they
# stand for when the commands are run here.
PLACEHOLDERS = {
    "TASK": "tasks/magnet.yaml",
    "PART_OR_TASK": "tasks/magnet.yaml",
    "K": "1",
    "trials.csv": "tasks/magnet_real_trials_example.csv",
    "IMAGES...": "tests/data/camera/calibration/*.jpg",
}


def _readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    commands = re.findall(r"`(gripopt [^`]*)`", text)
    commands += [line.split("&& ", 1)[1] for line in text.splitlines() if "&& gripopt " in line]
    return sorted({c.replace("\\|", "|") for c in commands})


def _help_examples() -> list[str]:
    parser = build_parser()
    epilogs = [parser.epilog] + [
        sub.epilog
        for action in parser._subparsers._group_actions
        for sub in action.choices.values()
    ]
    return sorted(
        {
            line.strip().removeprefix("example: ").strip()
            for epilog in epilogs
            for line in (epilog or "").splitlines()
            if "gripopt " in line and not line.strip().startswith("run ")
        }
    )


def _words(command: str) -> list[str]:
    """The command's arguments, optional [...] groups left out, placeholders filled in."""
    words = shlex.split(re.sub(r"\[[^\]]*\]", "", command))[1:]
    return [PLACEHOLDERS.get(w, w) for w in words]


@pytest.mark.parametrize("command", _readme_commands() + _help_examples())
def test_every_documented_command_parses_and_names_files_that_exist(command):
    words = _words(command)
    if words in (["--help"], ["COMMAND", "--help"]):
        return
    args = build_parser().parse_args(words)  # unknown options exit 2 (SystemExit)
    assert callable(args.run)
    for word in words:
        if word.startswith(("tasks/", "tests/data/")):
            assert list(ROOT.glob(word)), f"{command}: {word} does not exist"


SMALL = ["--set", "evaluation.n_trials=1"]


@pytest.mark.parametrize(
    "command",
    [
        "gripopt sweep tasks/magnet.yaml --axes x,z,Rx,Ry --range z=3mm,Rx=10deg "
        "--step 1.5mm,5deg --out sweep/",
        "gripopt export TASK --out DIR",
        "gripopt evaluate TASK --design d=1mm,w=2.4mm,alpha1=90deg,alpha2=110deg",
        "gripopt plan PART_OR_TASK",
        "gripopt compare TASK --real trials.csv --out DIR",
    ],
)
def test_the_documented_commands_run_on_the_bundled_example(command, tmp_path, monkeypatch):
    """Run as written (outputs in a temporary directory, one trial per offset)."""
    monkeypatch.chdir(ROOT)
    words = [str(tmp_path / "out") if w in ("DIR", "sweep/") else w for w in _words(command)]
    store = ["--store", str(tmp_path)] if words[0] in ("sweep", "compare") else []
    small = SMALL if words[0] in ("evaluate",) else []
    assert main(words + store + small) == 0


def test_sweep_without_axes_sweeps_the_tasks_uncertain_axes(tmp_path, capsys):
    out = tmp_path / "sweep"
    args = [
        "sweep",
        str(ROOT / "tasks" / "magnet.yaml"),
        "--out",
        str(out),
        "--store",
        str(tmp_path),
        "--step",
        "1mm,5deg",
    ]
    assert main(args) == 0
    header = (out / "sweep.csv").read_text().splitlines()[1:]
    axes = {line.split(",")[0] for line in header}
    assert axes == {"x", "z", "Rx", "Ry"}  # the magnet task's bounds; y and Rz are 0
