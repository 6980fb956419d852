"""Wall time of ``gripopt optimize`` by search method, the methods alternating in one run.

What a user waits for: each run is the command itself in a process of its own (start-up,
stage 1, the search, the validation and the files), into a fresh output root (so nothing
is reused from an earlier run's store). The caches of the part and of stage 1 are warmed
first by ``gripopt evaluate TASK --trials 1`` and shared by every run, so no method pays
them alone. The methods alternate (coordinate, auto, coordinate, auto, ...) so that a
drift of the machine falls on both; the ratio is of the medians.

Each run's summary (what the command prints) gives the chosen design, its f, the
designs and trials simulated and, for the auto search, the ties with their paired
intervals.

    python benchmarks/method_times.py --task tasks/trapezoid_eol_hybrid.yaml --repeats 2
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from _repository import add_task_overrides, task_file

#: The methods compared, in the order each round runs them.
METHODS = ("coordinate", "auto")


#: The summary's first line: "run ID: completed, N points, N designs simulated (N trials), ..."
SIMULATED = re.compile(r"(\d+) designs simulated \((\d+) trials\)")
#: The summary's line of the chosen design: "best: DESIGN  f = 0.1234".
BEST = re.compile(r"^best: (.*)  f = ([0-9.]+)$", re.MULTILINE)
#: The header of the auto search's tie lines: "N designs tie with the highest f ...".
TIES = re.compile(r"(\d+) designs tie with the highest f")


def _gripopt(arguments: Sequence[str], environment: dict[str, str]) -> tuple[float, str]:
    """Run ``python -m gripopt ARGUMENTS``; its wall time (s) and what it printed. A
    failure raises with the command's own error text."""
    start = time.perf_counter()
    completed = subprocess.run(
        [sys.executable, "-m", "gripopt", *arguments],
        env=environment,
        capture_output=True,
        text=True,
    )
    seconds = time.perf_counter() - start
    if completed.returncode != 0:
        raise RuntimeError(
            f"gripopt {' '.join(arguments)} exited {completed.returncode}:\n"
            f"{completed.stderr.strip()}"
        )
    return seconds, completed.stdout


def _run_record(printed: str) -> dict:
    """The chosen design, f, designs and trials simulated and the tie lines of a run's
    summary."""
    simulated, best = SIMULATED.search(printed), BEST.search(printed)
    if simulated is None or best is None:
        raise RuntimeError(f"no run summary in the command's output:\n{printed}")
    # The tie lines: "N designs tie with the highest f ..." and the N designs' lines after it.
    lines = printed.splitlines()
    header = next((i for i, line in enumerate(lines) if TIES.match(line)), None)
    ties = [] if header is None else lines[header : header + 1 + int(TIES.match(lines[header])[1])]
    return {
        "design": best.group(1),
        "objective": float(best.group(2)),
        "designs_simulated": int(simulated.group(1)),
        "trials_simulated": int(simulated.group(2)),
        "ties": ties,
    }


def measure(
    task: str | Path,
    methods: Sequence[str] = METHODS,
    repeats: int = 1,
    overrides: Sequence[str] = (),
    jobs: int | None = None,
    cache: str | Path | None = None,
    log=None,
) -> dict:
    """Time ``gripopt optimize task --method M`` for each method, ``repeats`` rounds.

    Parameters
    ----------
    task : str or Path
        The task file.
    methods : sequence of str
        Search methods, run in this order in every round.
    repeats : int
        Rounds.
    overrides : sequence of str
        ``--set`` values of every run.
    jobs : int, optional
        ``--jobs`` of every run (default: the command's, all cores).
    cache : str or Path, optional
        ``GRIPOPT_CACHE`` of every run (default: a temporary one, warmed first).
    log : callable, optional
        Called with a progress line.

    Returns
    -------
    dict
        ``runs`` (one per method and round: method, round, seconds, the chosen design
        and its f, the designs and trials simulated, the tie lines), ``median_s`` per
        method and, with both methods, ``ratio`` (auto's median over coordinate's).
    """
    if repeats < 1:
        raise ValueError(f"repeats must be at least 1; got {repeats}")
    if len(set(methods)) != len(methods):
        raise ValueError(f"a method is named more than once: {list(methods)}")
    log = log or (lambda line: None)
    task = Path(task)
    common = [argument for value in overrides for argument in ("--set", value)]
    if jobs is not None:
        common += ["--jobs", str(jobs)]
    runs = []
    with tempfile.TemporaryDirectory(prefix="method-times-") as scratch:
        environment = {**os.environ, "GRIPOPT_CACHE": str(cache or Path(scratch) / "cache")}
        warm, _ = _gripopt(["evaluate", str(task), "--trials", "1", *common], environment)
        log(f"caches warmed in {warm:.1f} s")
        for round_number in range(1, repeats + 1):
            for method in methods:
                out = Path(scratch) / f"{method}-{round_number}"
                seconds, printed = _gripopt(
                    ["optimize", str(task), "--method", method, "--out", str(out), *common],
                    environment,
                )
                run = {
                    "method": method,
                    "round": round_number,
                    "seconds": seconds,
                    **_run_record(printed),
                }
                runs.append(run)
                log(
                    f"{method} round {round_number}: {seconds:.1f} s, f "
                    f"{run['objective']:.4f}, {run['designs_simulated']} designs"
                )
    median_s = {
        method: statistics.median(r["seconds"] for r in runs if r["method"] == method)
        for method in methods
    }
    result = {
        "task": str(task),
        "overrides": list(overrides),
        "repeats": repeats,
        "warm_up_s": warm,
        "runs": runs,
        "median_s": median_s,
    }
    if {"coordinate", "auto"} <= set(methods):
        result["ratio"] = median_s["auto"] / median_s["coordinate"]
    return result


def markdown(result: dict) -> str:
    """A line per run, the medians and the ratio, then the last auto run's ties."""
    lines = [
        "| method | round | wall time | chosen design | f | designs simulated | trials simulated |",
        "|---|---:|---:|---|---:|---:|---:|",
    ]
    for run in result["runs"]:
        lines.append(
            f"| {run['method']} | {run['round']} | {run['seconds']:.1f} s | "
            f"{run['design']} | {run['objective']:.4f} | "
            f"{run['designs_simulated']} | {run['trials_simulated']} |"
        )
    lines.append("")
    for method, seconds in result["median_s"].items():
        lines.append(f"- median {method}: {seconds:.1f} s")
    if "ratio" in result:
        lines.append(f"- auto / coordinate: {result['ratio']:.2f}×")
    auto = [run for run in result["runs"] if run["method"] == "auto"]
    if auto and auto[-1]["ties"]:
        lines += ["", "The last auto run:", ""] + [f"> {line}" for line in auto[-1]["ties"]]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--task", default="tasks/trapezoid_eol_hybrid.yaml", help="task file (default: %(default)s)"
    )
    parser.add_argument(
        "--methods",
        nargs="+",
        default=list(METHODS),
        help="search methods, in each round's order (default: %(default)s)",
    )
    parser.add_argument("--repeats", type=int, default=1, help="rounds (default: 1)")
    add_task_overrides(parser, "task override of every run (repeatable)")
    parser.add_argument("--jobs", type=int, help="worker processes of every run")
    parser.add_argument("--out", help="write the result as JSON here")
    arguments = parser.parse_args(argv)
    if arguments.repeats < 1:
        parser.error("--repeats must be at least 1")
    if len(set(arguments.methods)) != len(arguments.methods):
        parser.error("--methods: name each method once")

    def log(line: str) -> None:
        sys.stderr.write(line + "\n")

    result = measure(
        task_file(arguments.task),
        arguments.methods,
        arguments.repeats,
        arguments.overrides,
        arguments.jobs,
        log=log,
    )
    sys.stdout.write(markdown(result))
    if arguments.out:
        Path(arguments.out).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
