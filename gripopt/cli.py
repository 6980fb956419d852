"""The ``gripopt`` command: subcommands, each with its arguments and ``run(args) -> int``.

This is the only module that prints. User errors print one clear message and exit 2
without a traceback (``--debug`` shows it).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import traceback
from pathlib import Path

from gripopt.common.files import output_file_problem, write_bytes_atomic, write_text_atomic

EXIT_USAGE = 2
#: Most frames ``replay`` renders (40 is the default; a frame takes about 0.1 s).
MAX_FRAMES = 500


class UserError(Exception):
    """A problem the user can fix (bad input, missing service): exit 2, no traceback."""


def _user_errors() -> tuple[type[BaseException], ...]:
    from gripopt.camera import CameraError
    from gripopt.evaluation.parallel import ParallelError
    from gripopt.evidence.sim_vs_real import RealTrialsError
    from gripopt.evidence.sweeps import EvidenceError
    from gripopt.jobs.optimize import RunError
    from gripopt.search.store import StoreError
    from gripopt.sms.stage1 import SMSError
    from gripopt.task import TaskError

    return (
        UserError,
        TaskError,
        ParallelError,
        RunError,
        StoreError,
        RealTrialsError,
        EvidenceError,
        SMSError,
        CameraError,
    )


# ---------------------------------------------------------------------------------------
# Shared arguments


def _command(subparsers, name: str, **kwargs) -> argparse.ArgumentParser:
    """A subcommand; its help epilog (with the example) is printed as written."""
    return subparsers.add_parser(
        name, formatter_class=argparse.RawDescriptionHelpFormatter, **kwargs
    )


def _add_task_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("task", help="task file (YAML)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a task field, e.g. --set gripper.max_force='5 N' (repeatable)",
    )


def _add_engine_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--engine",
        choices=("pybullet", "mujoco"),
        default=None,
        help="physics engine of the trials (default: the task's evaluation.engine, pybullet)",
    )


def _add_parallel_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="worker processes (default: all cores; at most 4 per core)",
    )
    parser.add_argument("--backend", default="loky", help="loky (local, default) or dask")
    parser.add_argument("--scheduler", default=None, help="Dask scheduler, e.g. tcp://HOST:8786")


def _load(args):
    """Load and validate the task; plan its grasp when it says ``grasp: auto``."""
    from gripopt.planning.grasps import with_planned_grasp
    from gripopt.task import TaskError, load_task

    overrides = list(args.overrides)
    if getattr(args, "engine", None) is not None:  # --engine is a shorthand of this --set
        overrides.append(f"evaluation.engine={args.engine}")
    task = load_task(args.task, overrides)
    try:
        task, planned = with_planned_grasp(task)
    except ValueError as error:
        raise TaskError(str(error)) from None
    if planned is not None:
        from gripopt.planning.grasps import LOW_SCORE

        fragment = planned.to_fragment()
        print(
            f"grasp: auto -> position {', '.join(fragment['position'])}; rotation "
            f"{', '.join(fragment['rotation'])} (score {planned.score:.3f})",
            file=sys.stderr,
        )
        if planned.score < LOW_SCORE:
            print(f"warning: the planned grasp scores {planned.score:.3f}, below {LOW_SCORE}: "
                  f"check it with gripopt plan {args.task} --plot grasps.png", file=sys.stderr)
        _warn_if_reference_not_held(task)
    return task


def _warn_if_reference_not_held(task) -> None:
    """Simulate the planned grasp's unperturbed trial once and warn before the real work
    when the task's fingers do not hold it (every variant's reference)."""
    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evaluation.parallel import Executor

    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor, n_trials=1)
        references = evaluator.trials.subset(evaluator.trials.is_reference)
        (scored,) = evaluator.simulate([(task.design, references)])
    lost = [i for i, (result, _) in enumerate(scored) if result.status != "held"]
    for variant in lost:
        print(f"warning: the planned grasp's reference trial (variant {variant}) ends "
              f"'{scored[variant][0].status}' with the task's design: the planned pose may "
              "not suit these fingers", file=sys.stderr)


def _add_units_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--units", choices=("mm", "m"), default="mm",
        help="unit of the finger STLs (default mm, what slicers read; the URDF stays in SI)",
    )


def _add_design_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--design",
        default=None,
        help="design values, e.g. d=1mm,w=2.4mm; a best.yaml; or 'best': the best design of "
        "the latest finished run of this task in the store",
    )
    parser.add_argument(
        "--run", dest="from_run", default=None, metavar="RUN_DIR",
        help="use the best design of this run directory (its best.yaml)",
    )


def _add_output_arguments(parser: argparse.ArgumentParser) -> None:
    """``--out`` and ``--store`` of the commands that simulate through the store."""
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--store", default=None, help="store root (default: the task's output)")


def _design(args, task, fingers=None):
    """The design of ``--design``; else stage 1's (B*, t*) for a family with a stage 1
    (said on the first line, with any bound warning), else the task's.

    ``fingers`` : the task's FingerBuilder, whose stage 1 is then reused by the job.
    """
    from gripopt.task import parse_design_values

    run_dir = getattr(args, "from_run", None)
    if run_dir is not None:
        if args.design:
            raise UserError("give --design or --run, not both")
        best = Path(run_dir) / "best.yaml"
        if not best.is_file():
            raise UserError(f"--run {run_dir}: no best.yaml in it (is it a finished run?)")
        design = parse_design_values(str(best), task)
        print(f"design: {design.describe()}, the best of the run {run_dir}")
        return design
    if args.design == "best":
        run = _latest_finished_run(task)
        if run is None:
            raise UserError(
                f"--design best: the store in {task.output} has no finished run of task "
                f"{task.name!r}; run gripopt optimize first, or give --run RUN_DIR"
            )
        design = task.design.with_values(run["best"]["values"])
        print(f"design: {design.describe()}, the best of the latest finished run "
              f"{run['run_dir']}")
        return design
    if args.design:
        return parse_design_values(args.design, task)
    latest = _latest_finished_run(task, is_required=False)
    if latest is not None:
        print(f"note: a finished run of this task exists ({latest['run_dir']}); "
              "--design best uses its best design, this command the task's own")
    start = fingers.stage1_design(task.design) if fingers is not None else None
    if start is None:
        return task.design
    print(f"design: stage 1's most compact feasible {start.describe()} (the start of an "
          "SMS task; --design to choose another)")
    for warning in fingers.stage1_bound_warnings():
        print(f"warning: {warning}", file=sys.stderr)
    return start


def _latest_finished_run(task, is_required: bool = True):
    """The latest completed run of ``task`` in the store of its output root, or None.

    ``is_required`` False: a store that cannot be read counts as none (the lookup is
    only for a note; the command itself does not need the store).
    """
    from gripopt.search.store import FILE_NAME, Store, StoreError

    if not (task.output / FILE_NAME).is_file():
        return None
    try:
        with Store(task.output) as store:
            finished = [r for r in store.runs() if r["task"] == task.name
                        and r["status"] == "completed" and (r.get("best") or {}).get("values")]
    except StoreError:
        if is_required:
            raise
        return None
    return finished[-1] if finished else None


def _warn_limits(evaluator, design) -> None:
    """Say before simulating when a limit makes f = 0 whatever the trials do."""
    for reason in evaluator.limit_reasons(design):
        print(f"warning: f will be 0 for {design.describe()}: {reason}", file=sys.stderr)


def _jobs(args) -> int | None:
    """``--jobs``, checked: at least 1; above :func:`gripopt.evaluation.parallel.max_jobs` it is
    capped, and the cap is said."""
    from gripopt.evaluation.parallel import max_jobs
    from gripopt.task import integer, option_value

    if args.jobs is None:
        return None
    jobs = option_value("--jobs", args.jobs, integer(None, 1))
    if jobs > max_jobs():
        print(
            f"--jobs {jobs} is more than {max_jobs()} (4 per core); using {max_jobs()}",
            file=sys.stderr,
        )
        jobs = max_jobs()
    return jobs


def _executor(args):
    from gripopt.evaluation.parallel import Executor

    return Executor(n_jobs=_jobs(args), backend=args.backend, scheduler=args.scheduler)


def _trial_options(args) -> None:
    """Check ``--trials`` and ``--seed`` by the declarations of the task fields they
    override (``evaluation.n_trials``, ``evaluation.seed``), before anything is loaded."""
    from gripopt.task import Evaluation, declared_field, option_value

    option_value("--trials", args.trials, declared_field(Evaluation, "n_trials"))
    option_value("--seed", args.seed, declared_field(Evaluation, "seed"))


def _output_file(value: str | None, flag: str) -> Path | None:
    """The path of an output file option, checked before the work (None when not given)."""
    if value is None:
        return None
    problem = output_file_problem(value)
    if problem:
        raise UserError(f"{flag} {value} {problem}")
    return Path(value)


def _write_or_rescue(path: Path, text: str, flag: str) -> None:
    """Write a result that lives nowhere else (no store): when the write fails after the
    work, keep the text in a file of the temporary directory and say where."""
    import tempfile

    try:
        write_text_atomic(path, text)
        return
    except OSError as error:
        reason = error.strerror
    try:
        handle, rescued = tempfile.mkstemp(prefix="gripopt-", suffix=f"-{path.name}")
        with os.fdopen(handle, "w", encoding="utf-8") as file:
            file.write(text)
        kept = f"the result is kept in {rescued}; move it where you want it"
    except OSError:
        kept = "it could not be kept elsewhere either; re-run with a writable path"
    raise UserError(f"cannot write {flag} {path} ({reason}); {kept}")


def _store_remedy(args, root: Path) -> str:
    """What to tell the user when a store-backed command could not write its files."""
    import shlex

    from gripopt.search.store import FILE_NAME

    store = root if root.suffix == ".sqlite" else root / FILE_NAME
    return (
        f"the simulated trials are in the store {store}: fix the output and run "
        f"'{shlex.join(['gripopt', *args.argv])}' again; it takes them from the store "
        "(nothing is simulated again)"
    )


def _progress(total: int, description: str):
    """A progress bar on a terminal; without one, a line every 10 % (logs, CI)."""
    from tqdm import tqdm

    if not sys.stderr.isatty():
        return _ProgressLines(total, description)
    return tqdm(total=total, desc=description, unit="trial", file=sys.stderr, leave=False)


class _ProgressLines:
    """Progress for a stderr that is no terminal: a line per step instead of a bar that
    would print nothing for minutes. Steps are every 10 % of ``total`` (``update``) or
    what the caller marks (``line``); each line gives done / total, the elapsed time and
    an estimate of the time left."""

    def __init__(self, total: int, description: str):
        self.total, self.description = max(int(total), 0), description
        self.done, self.start, self.next_tenth = 0, time.perf_counter(), 1

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        return False

    def update(self, n: int = 1) -> None:
        self.done += n
        if self.total and self.done * 10 >= self.next_tenth * self.total:
            self.next_tenth = self.done * 10 // self.total + 1
            self.line()

    def line(self, extra: str = "") -> None:
        elapsed = time.perf_counter() - self.start
        remaining = ""
        if 0 < self.done < self.total:
            remaining = f", about {elapsed / self.done * (self.total - self.done):.0f} s left"
        text = f"{self.description}: {self.done}/{self.total}{extra}, {elapsed:.0f} s{remaining}"
        print(text, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------
# export


def add_export(subparsers) -> None:
    parser = _command(
        subparsers,
        "export",
        help="write the task's finger STLs and a gripper URDF",
        description="Write left.stl, right.stl and gripper.urdf for the task's current design.",
        epilog="example: gripopt export tasks/magnet.yaml --out fingers/",
    )
    _add_task_arguments(parser)
    parser.add_argument("--out", required=True, help="output directory")
    _add_design_argument(parser)
    _add_units_argument(parser)
    parser.set_defaults(run=run_export)


def run_export(args) -> int:
    from gripopt.common.units import format_si
    from gripopt.evaluation.fingers import FingerBuilder, write_fingers

    out = Path(args.out)
    _check_writable(out)
    task = _load(args)
    builder = FingerBuilder(task)
    design = _design(args, task, builder)
    geometry = builder.geometry(design)
    try:
        names = write_fingers(geometry, design, task.gripper, out, units=args.units)
    except OSError as error:
        raise UserError(f"cannot write the fingers to {out} ({error.strerror})") from None
    print(f"design: {design.family} {design.describe()}")
    print(f"finger volume {format_si(geometry.volume, 'volume')} (each, the larger side)")
    for name in names:
        print(out / name)
    return 0


def _check_writable(directory: Path) -> None:
    if directory.exists() and not directory.is_dir():
        raise UserError(f"the output directory {directory} is a file, not a directory")
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UserError(
            f"cannot create the output directory {directory}: {error.strerror}"
        ) from None
    if not os.access(directory, os.W_OK):
        raise UserError(f"the output directory {directory} is not writable")


# ---------------------------------------------------------------------------------------
# evaluate


def add_evaluate(subparsers) -> None:
    parser = _command(
        subparsers,
        "evaluate",
        help="simulate the trial set for one design and print its quality indices",
        description="Simulate the task's trial set for its current design (or --design) and "
        "print the outcome counts and the quality indices.",
        epilog="example: gripopt evaluate tasks/magnet.yaml --design "
        "d=1mm,w=2.4mm,alpha1=90deg,alpha2=110deg --json eval.json",
    )
    _add_task_arguments(parser)
    _add_engine_argument(parser)
    _add_design_argument(parser)
    parser.add_argument("--trials", type=int, default=None, help="perturbed trials per variant")
    parser.add_argument("--seed", type=int, default=None, help="seed of the trial set")
    parser.add_argument("--robustness", action="store_true", help="also compute R")
    _add_parallel_arguments(parser)
    parser.add_argument("--json", default=None, help="write the evaluation as JSON")
    parser.add_argument("--trials-csv", default=None, help="write one row per trial")
    parser.set_defaults(run=run_evaluate)


def run_evaluate(args) -> int:
    from gripopt.evaluation.evaluator import Evaluator, trials_csv
    from gripopt.evaluation.fingers import FingerBuilder

    _trial_options(args)
    json_path = _output_file(args.json, "--json")
    csv_path = _output_file(args.trials_csv, "--trials-csv")
    task = _load(args)
    builder = FingerBuilder(task)
    design = _design(args, task, builder)
    start = time.perf_counter()
    with _executor(args) as executor:
        evaluator = Evaluator(
            task,
            executor,
            n_trials=args.trials,
            seed=args.seed,
            with_robustness=args.robustness,
            fingers=builder,
        )
        _warn_limits(evaluator, design)
        with _progress(evaluator.trial_count(), "trials") as bar:
            evaluation = evaluator.evaluate(design, progress=bar.update)
    wall = time.perf_counter() - start
    print(f"design: {design.family} {design.describe()}")
    print(
        f"trials: {evaluation.n_trials} perturbed (+{len(evaluator.parts)} reference), "
        f"seed {evaluation.seed}, {wall:.1f} s"
    )
    print("outcomes: " + ", ".join(f"{k} {v}" for k, v in evaluation.counts.items()))
    print(_index_table(evaluation, task.objective.weights.as_dict()))
    print(evaluator.coverage_note())
    for reason in evaluation.zero_reasons:
        print(f"why f = 0: {reason}")
    results = []
    if json_path:
        results.append((json_path, json.dumps(evaluation.document(), indent=1) + "\n", "--json"))
    if csv_path:
        results.append(
            (csv_path, trials_csv([r.as_dict() for r in evaluation.records]), "--trials-csv")
        )
    for path, text, flag in results:
        _write_or_rescue(path, text, flag)
    return 0


def _index_table(evaluation, weights: dict[str, float]) -> str:
    from gripopt.evaluation.quality import INDEX_LABELS

    lines = ["index            value   weight  95% interval"]
    for key, label in INDEX_LABELS.items():
        value = evaluation.indices[key]
        shown = "   n/a" if value != value else f"{value:6.3f}"
        interval = evaluation.intervals.get(key)
        text = f"[{interval[0]:.3f}, {interval[1]:.3f}]" if interval else ""
        lines.append(f"{key} {label:<13} {shown}  {weights[key]:6.3g}  {text}")
    lines.append(f"objective f      {evaluation.objective:6.3f}")
    fractions = evaluation.fractions
    lines.append(f"S counts every held grasp: success {fractions['success']:.3f} + "
                 f"misaligned {fractions['misaligned']:.3f}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------
# optimize


def add_optimize(subparsers) -> None:
    parser = _command(
        subparsers,
        "optimize",
        help="search the design space and write the best fingers with their evidence",
        description="Search the free design variables of the task's finger family on one "
        "trial set and write OUT/<task>/<run-id>/: the best fingers (STL, URDF), best.yaml, "
        "history.csv, plots/slices.png and report.html. Evaluations are kept in "
        "OUT/gripopt.sqlite: a design evaluated before costs nothing, and an interrupted "
        "run (Ctrl-C) continues with --resume.",
        epilog="examples:\n  gripopt optimize tasks/magnet.yaml\n"
        "  gripopt optimize tasks/magnet.yaml --method nelder-mead --jobs 2\n"
        "  gripopt optimize tasks/magnet.yaml --resume",
    )
    _add_task_arguments(parser)
    _add_engine_argument(parser)
    parser.add_argument("--out", default=None, help="output root (default: the task's output)")
    parser.add_argument(
        "--method", default=None, help="coordinate | nelder-mead | differential-evolution"
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue the last interrupted run of this task"
    )
    _add_parallel_arguments(parser)
    _add_units_argument(parser)
    parser.set_defaults(run=run_optimize)


def run_optimize(args) -> int:
    from tqdm import tqdm

    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.jobs.optimize import check_output_root, planned_evaluations, run_optimization
    from gripopt.search.store import Store
    from gripopt.task import Optimizer, declared_field, option_value

    option_value("--method", args.method, declared_field(Optimizer, "method"))
    task = _load(args)
    root = Path(args.out) if args.out else task.output
    check_output_root(root)
    method = args.method or task.optimizer.method
    with _executor(args) as executor, Store(root) as store:
        evaluator = Evaluator(task, executor)
        if task.free:
            _warn_limits(evaluator, evaluator.fingers.stage1_design(task.design) or task.design)
            for warning in evaluator.fingers.stage1_bound_warnings():
                print(f"warning: {warning}", file=sys.stderr)
        total = planned_evaluations(task, method) if task.free else 0
        is_terminal = sys.stderr.isatty()
        bar_type = tqdm if is_terminal else None
        with (bar_type(total=total, desc="evaluations", unit="design", file=sys.stderr,
                       leave=False) if is_terminal
              else _ProgressLines(total, "evaluations")) as bar:
            best = {"f": -1.0, "stage": None, "trials": 0}

            def stage_line() -> None:
                bar.line(f" after {best['stage']}, {best['trials']} trials, "
                         f"best f {best['f']:.3f}")

            def on_point(point) -> None:
                if is_terminal:
                    best["f"] = max(best["f"], point.objective)
                    bar.update(1)
                    bar.set_postfix(best_f=f"{best['f']:.3f}")
                    return
                # One line per slice / simplex step / generation: a new stage marks the
                # previous one finished (its trials are all simulated by then).
                if best["stage"] is not None and point.stage != best["stage"]:
                    stage_line()
                best["stage"] = point.stage
                best["f"] = max(best["f"], point.objective)
                best["trials"] = evaluator.n_trials_simulated
                bar.done += 1

            summary = run_optimization(
                task,
                evaluator,
                store,
                root,
                method=args.method,
                resume=args.resume,
                units=args.units,
                on_point=on_point,
            )
            if not is_terminal and best["stage"] is not None:
                stage_line()
    reused = summary.n_evaluations_reused
    print(
        f"run {summary.run_id}: {summary.status}, {summary.n_points} points, "
        f"{summary.n_evaluations_simulated} designs simulated "
        f"({summary.n_trials_simulated} trials), {reused} taken from the store, "
        + (
            f"{summary.n_evaluations_infeasible} outside the SMS feasible set, "
            if summary.n_evaluations_infeasible
            else ""
        )
        + f"{summary.wall_time:.1f} s"
    )
    if summary.status == "interrupted":
        print(
            f"interrupted; continue with: gripopt optimize {args.task} --resume"
            + (f" --out {args.out}" if args.out else ""),
            file=sys.stderr,
        )
        return 130
    best_design = task.design.with_values(summary.best.values)
    print(f"best: {best_design.describe()}  f = {summary.best.objective:.4f}")
    print(
        "indices: " + ", ".join(f"{k} {v:.3f}" for k, v in summary.best.indices.items() if v == v)
    )
    from gripopt.jobs.optimize import validation_lines

    for line in validation_lines(summary.validation):
        print(line)
    if summary.stop_reason == "zero_objective":
        print("stopped early: the start and every design of the first slice scored f = 0")
    for reason in summary.zero_reasons:
        print(f"why f = 0: {reason}")
    print(f"results: {summary.run_dir}/report.html")
    return 0


# ---------------------------------------------------------------------------------------
# replay


def _scored_status(evaluator, design, trial: int) -> str:
    """The class ``evaluate`` gives trial K: simulated with its variant's reference,
    so held trials read ``success`` or ``misaligned``."""
    import numpy as np

    trials = evaluator.trials
    variant = trials.variants[trial]
    reference = int(np.flatnonzero((trials.variants == variant) & trials.is_reference)[0])
    picked = sorted({reference, trial})
    subset = trials.subset(np.isin(np.arange(len(trials)), picked))
    (scored,) = evaluator.simulate([(design, subset)])
    records = evaluator.records(subset, [result for result, _ in scored])
    return records[picked.index(trial)].status


def _phase(tcp_position, spec) -> str:
    """The protocol's phase at a frame, from where the TCP is (world frame, m)."""
    _, y, z = tcp_position
    if abs(y) > 1e-6:
        return "motion"
    if z < 1e-6:
        return "closing"
    return "lift" if z < spec.lift_distance - 1e-4 else "hold"


def add_replay(subparsers) -> None:
    parser = _command(
        subparsers,
        "replay",
        help="render one trial headless into an animated GIF, to see why a grasp failed",
        description="Re-simulate trial K of the task's trial set (0 = the unperturbed "
        "reference; the numbering of 'evaluate --json' and --trials-csv) and render it "
        "from two viewpoints with pybullet's TinyRenderer.",
        epilog="example: gripopt replay tasks/magnet.yaml --trial 3 --out trial3.gif",
    )
    _add_task_arguments(parser)
    parser.add_argument("--trial", type=int, required=True, help="trial index K")
    parser.add_argument("--out", required=True, help="GIF file, or a directory for PNG frames")
    _add_design_argument(parser)
    parser.add_argument("--trials", type=int, default=None, help="as for evaluate")
    parser.add_argument("--seed", type=int, default=None, help="as for evaluate")
    parser.add_argument(
        "--frames",
        type=int,
        default=40,
        help=f"number of frames (default 40, at most {MAX_FRAMES})",
    )
    parser.set_defaults(run=run_replay)


def run_replay(args) -> int:
    import numpy as np

    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evaluation.fingers import FingerBuilder
    from gripopt.evaluation.parallel import Executor
    from gripopt.report.animation import captioned, write_gif, write_png_frames
    from gripopt.sim import render_trial
    from gripopt.task import integer, option_value

    _trial_options(args)
    option_value("--frames", args.frames, integer(40, 1, MAX_FRAMES))
    option_value("--trial", args.trial, integer(0, 0))
    out = Path(args.out)
    if out.suffix.lower() == ".gif":
        _output_file(args.out, "--out")
    else:
        _check_writable(out)
    task = _load(args)
    builder = FingerBuilder(task)
    design = _design(args, task, builder)
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(
            task, executor, n_trials=args.trials, seed=args.seed, fingers=builder
        )
        specs = evaluator.specs(design)
        if not 0 <= args.trial < len(specs):
            raise UserError(
                f"--trial must be in 0 … {len(specs) - 1} for this trial set; got {args.trial}"
            )
        spec = specs[args.trial]
        status = _scored_status(evaluator, design, args.trial)
        size = max(part.max_radius for part in evaluator.parts)
        moments = []
        frames = render_trial(spec, n_frames=args.frames, camera_distance=max(0.06, 12 * size),
                              moments=moments)
    frames = [captioned(frame, f"trial {args.trial}: {status} | t = {time_:.2f} s | "
                        f"{_phase(position, spec)}")
              for frame, (time_, position) in zip(frames, moments or [(0.0, (0, 0, 0))])]
    delta = evaluator.trials.deltas[args.trial]
    print(
        f"trial {args.trial}: variant {evaluator.trials.variants[args.trial]}, status "
        f"{status}, perturbation x y z = {delta[:3] * 1e3} mm, "
        f"Rx Ry Rz = {np.degrees(delta[3:])} deg"
    )
    try:
        if out.suffix.lower() == ".gif":
            write_gif(frames, out)
            print(f"wrote {out} ({len(frames)} frames)")
        else:
            names = write_png_frames(frames, out)
            print(f"wrote {len(names)} frames to {out}/")
    except OSError as error:
        raise UserError(
            f"cannot write --out {out} ({error.strerror}); replaying the trial again costs "
            "a few seconds: re-run with a writable path"
        ) from None
    return 0


# ---------------------------------------------------------------------------------------
# bench


def add_bench(subparsers) -> None:
    parser = _command(
        subparsers,
        "bench",
        help="measure simulator throughput, evaluator overhead and the magnet optimization",
        description="Measure side by side in one run: the bare trial loop vs the "
        "evaluator's per-trial cost, trials/s on 1 and 2 workers, the magnet task's "
        "optimization end to end, part-shaped finger trials and the trapezoid's stage 2 "
        "and baselines with and without cruise skipping, and peak memory.",
        epilog="example: gripopt bench --json bench.json",
    )
    parser.add_argument(
        "--task",
        default=str(Path(__file__).resolve().parents[1] / "tasks" / "magnet.yaml"),
        help="task to measure on",
    )
    parser.add_argument("--trials", type=int, default=40, help="trials per measurement")
    parser.add_argument(
        "--part-trials",
        type=int,
        default=8,
        help="trapezoid and bevel-gear trials timed per cruise mode",
    )
    parser.add_argument(
        "--no-optimization",
        action="store_true",
        help="skip the end-to-end runs (optimizations, baselines)",
    )
    parser.add_argument("--json", default=None, help="write the figures as JSON")
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    parser.set_defaults(run=run_bench)


def run_bench(args) -> int:
    from gripopt.jobs import bench
    from gripopt.task import Evaluation, declared_field, option_value, read_input_text

    option_value("--trials", args.trials, declared_field(Evaluation, "n_trials"))
    json_path = _output_file(args.json, "--json")
    read_input_text(args.task, "task file")  # a missing or unreadable task fails now
    result = bench.run_bench(
        args.task,
        n_trials=args.trials,
        n_part_trials=args.part_trials,
        with_optimization=not args.no_optimization,
        progress=lambda stage: print(f"… {stage}", file=sys.stderr),
    )
    print(bench.format_markdown(result) if args.markdown else bench.format_table(result))
    if json_path:
        _write_or_rescue(json_path, json.dumps(result, indent=1) + "\n", "--json")
    return 0


# ---------------------------------------------------------------------------------------
# sweep, compare


def _store_root(args, task) -> Path:
    from gripopt.jobs.optimize import check_output_root

    root = Path(args.store) if args.store else task.output
    check_output_root(root)
    return root


def _simulated_sweep(args, task, design, trials, fingers=None):
    """Simulate a sweep trial set, or take it from the store (``--store``)."""
    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evidence import sweeps as evidence
    from gripopt.search.store import Store

    with _executor(args) as executor, Store(_store_root(args, task)) as store:
        evaluator = Evaluator(task, executor, fingers=fingers)
        with _progress(len(trials), "trials") as bar:
            return evidence.simulate_sweep(evaluator, store, design, trials, bar.update)


def add_sweep(subparsers) -> None:
    parser = _command(
        subparsers,
        "sweep",
        help="offset the grasp one axis at a time and chart the outcome per offset",
        description="Simulate the reference grasp offset along one axis at a time (the "
        "cutout paper's §4 experiments) and write sweep.csv and plots/sweep.png (stacked "
        "success / misaligned / failure per offset, the paper's Fig. 6). Ranges default to "
        "twice the task's uncertainty bounds, steps to a tenth of the range.",
        epilog="example: gripopt sweep tasks/magnet.yaml --axes x,z,Rx,Ry "
        "--range z=3mm,Rx=10deg --step 0.5mm,1deg --out sweep/",
    )
    _add_task_arguments(parser)
    _add_engine_argument(parser)
    parser.add_argument(
        "--axes", default=None,
        help="axes to sweep, e.g. y,z,Rx (default: the axes the task's uncertainty perturbs)",
    )
    parser.add_argument(
        "--range", default=None, help="half-range: 3mm (all linear axes) or z=3mm,Rx=10deg"
    )
    parser.add_argument("--step", default=None, help="offset step, same syntax as --range")
    _add_design_argument(parser)
    _add_output_arguments(parser)
    _add_parallel_arguments(parser)
    parser.set_defaults(run=run_sweep)


def run_sweep(args) -> int:
    from gripopt.evaluation.fingers import FingerBuilder
    from gripopt.evidence import sim_vs_real as compare
    from gripopt.evidence import sweeps as evidence

    task = _load(args)
    builder = FingerBuilder(task)
    design = _design(args, task, builder)
    axes = evidence.sweep_axes(args.axes or evidence.uncertain_axes(task))
    ranges = evidence.parse_axis_values(args.range, axes, "range")
    steps = evidence.parse_axis_values(args.step, axes, "step")
    defaults = evidence.default_ranges(
        task.uncertainty.bounds.as_array(), [a for a in axes if a not in ranges]
    )
    ranges = {axis: ranges.get(axis, defaults.get(axis)) for axis in axes}
    steps = {axis: steps.get(axis, ranges[axis] / 5) for axis in axes}
    evidence.check_sweep_size(ranges, steps, 1 + len(task.variants))
    trials = compare.sweep_trial_set(axes, ranges, steps, n_variants=1 + len(task.variants))
    out = Path(args.out)
    _check_writable(out)
    outcome = _simulated_sweep(args, task, design, trials, builder)
    args.after_work = _store_remedy(args, _store_root(args, task))
    evidence.write_sweep(outcome, out, f"{task.name}: {design.family} {design.describe()}")
    print(f"design: {design.family} {design.describe()}")
    print(f"{len(trials)} trials ({outcome.n_simulated} simulated, the rest from the store)")
    print(f"wrote {out / 'sweep.csv'} and {out / 'plots' / 'sweep.png'}")
    return 0


def add_compare(subparsers) -> None:
    parser = _command(
        subparsers,
        "compare",
        help="set simulated outcomes beside real grasp trials (sim-vs-real report)",
        description="Read real grasp trials (CSV, docs/real_trials.md), simulate the same "
        "offsets (or re-use them from the store) and write plots/raw.png (real above, "
        "simulated below), plots/filtered.png (success probability after a 1 mm / 2 deg "
        "median filter) and report.html with the agreement figures per axis.",
        epilog="example: gripopt compare tasks/magnet.yaml --real "
        "tasks/magnet_real_trials_example.csv --out compare/",
    )
    _add_task_arguments(parser)
    _add_engine_argument(parser)
    parser.add_argument("--real", required=True, help="CSV file of real trials")
    _add_design_argument(parser)
    _add_output_arguments(parser)
    _add_parallel_arguments(parser)
    parser.set_defaults(run=run_compare)


def run_compare(args) -> int:
    from gripopt.evaluation.fingers import FingerBuilder
    from gripopt.evidence import sim_vs_real as compare
    from gripopt.evidence import sweeps as evidence
    from gripopt.report import html, plots, sweeps

    real = compare.read_real_trials(args.real)
    out = Path(args.out)
    _check_writable(out)
    task = _load(args)
    builder = FingerBuilder(task)
    design = _design(args, task, builder)
    trials = compare.sweep_trial_set_from_offsets(real.offsets_by_axis())
    outcome = _simulated_sweep(args, task, design, trials, builder)
    args.after_work = _store_remedy(args, _store_root(args, task))
    real_table = real.table()
    result = compare.agreement(real, outcome.table)
    raw = plots.figure_png_bytes(
        sweeps.plot_raw_comparison(sweeps.raw_comparison_data(real_table, outcome.table))
    )
    filtered = plots.figure_png_bytes(
        sweeps.plot_filtered_comparison(sweeps.filtered_comparison_data(real_table, outcome.table))
    )
    write_bytes_atomic(out / "plots" / "raw.png", raw)
    write_bytes_atomic(out / "plots" / "filtered.png", filtered)
    write_text_atomic(out / "sweep.csv", evidence.sweep_csv(outcome.table))
    rows = evidence.agreement_rows(result)
    html.write_report(
        {
            "title": f"gripopt — {task.name}: simulation beside real trials",
            "summary": [
                ("task", str(task.source)),
                ("design", f"{design.family} {design.describe()}"),
                ("real trials", f"{args.real} ({len(real)} grasps)"),
                ("simulated trials", f"{len(trials)} ({outcome.n_simulated} simulated now)"),
            ],
            "images": [
                ("Raw outcomes: real (top) and simulated (bottom), cutout paper Fig. 6", raw),
                ("Success probability after the median filter, cutout paper Fig. 7", filtered),
            ],
            "tables": [("Agreement per axis", evidence.AGREEMENT_COLUMNS, rows)],
            "reproduce": f"gripopt compare {args.task} --real {args.real} --out {args.out}",
        },
        out / "report.html",
    )
    print("axis  majority agreement  kappa")
    for row in rows:
        print(f"{row[0]:<5} {row[4]:18.3f}  {row[5]:.3f}")
    print(f"wrote {out / 'report.html'}")
    return 0


# ---------------------------------------------------------------------------------------
# sms


def add_sms(subparsers) -> None:
    parser = _command(
        subparsers,
        "sms",
        help="uncertainty-aware fingers: SMS envelope, (B, t) selection, base + insert STLs",
        description="Stage 1 of the Skin Model Shape fingers (SMS paper, docs/concepts.md): unite "
        "the part and its worn variants, sweep them over the pose bounds, choose the "
        "most compact feasible (B, t), size the finger by stiffness and build the rigid "
        "base with an undercut-free cavity and the compliant insert. Writes "
        "left_base.stl, right_base.stl, left_insert.stl, right_insert.stl, gripper.urdf, "
        "selection.json, plots/feasibility.png and plots/envelope.png.",
        epilog="example: gripopt sms tasks/trapezoid_eol.yaml --out sms/",
    )
    _add_task_arguments(parser)
    _add_engine_argument(parser)
    parser.add_argument("--out", required=True, help="output directory")
    _add_units_argument(parser)
    parser.set_defaults(run=run_sms)


def run_sms(args) -> int:
    from gripopt.jobs.sms import run_sms_stage

    task = _load(args)
    out = Path(args.out)
    _check_writable(out)
    outcome = run_sms_stage(task, out, units=args.units)
    print(
        f"stage 1: B* = {outcome.B * 1e3:.2f} mm, t* = {outcome.t * 1e3:.2f} mm, "
        f"A* = {outcome.A * 1e6:.1f} mm² (Amin {outcome.Amin * 1e6:.1f} mm²)"
    )
    print(
        f"finger: H = {outcome.H * 1e3:.2f} mm (eq. 4), total thickness "
        f"{outcome.total_thickness * 1e3:.2f} mm"
    )
    print("grid cells: " + ", ".join(f"{k} {v}" for k, v in outcome.counts.items()))
    for warning in outcome.bound_warnings:
        print(f"warning: {warning}", file=sys.stderr)
    print(f"envelope + selection {outcome.stage_time:.2f} s, fingers {outcome.geometry_time:.2f} s")
    for name in outcome.files:
        print(out / name)
    return 0


# ---------------------------------------------------------------------------------------
# baselines


def add_baselines(subparsers) -> None:
    parser = _command(
        subparsers,
        "baselines",
        help="compare flat, cutout, nominal_cut and sms fingers on one trial set",
        description="Evaluate the standard flat finger, a cutout (the task's, a run's best, "
        "or the cutout paper's optimum), the state-of-the-art nominal_cut finger and the "
        "SMS finger (stage 1's B*, t*) on the same trial set for every part variant; "
        "write baselines.csv, plots/rotation_error.png (the SMS paper's Fig. 7 form) and "
        "report.html.",
        epilog="example: gripopt baselines tasks/trapezoid_eol.yaml --out baselines/",
    )
    _add_task_arguments(parser)
    _add_engine_argument(parser)
    parser.add_argument(
        "--cutout",
        default=None,
        help="the cutout to compare: d=1mm,w=2.4mm,... or a run's best.yaml",
    )
    _add_output_arguments(parser)
    _add_parallel_arguments(parser)
    parser.set_defaults(run=run_baselines)


def run_baselines(args) -> int:
    import dataclasses

    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evidence import baselines
    from gripopt.report import baselines as baseline_plots
    from gripopt.report import html, plots
    from gripopt.search.store import Store
    from gripopt.task import parse_design_values

    out = Path(args.out)
    _check_writable(out)
    task = _load(args)
    cutout = None
    if args.cutout:
        as_cutout = dataclasses.replace(
            task, design=task.design.with_values({}).__class__("cutout", B=task.design.B)
        )
        cutout = parse_design_values(args.cutout, as_cutout, "--cutout")
    variant_names = ["nominal", *(m.path.stem for m in task.variants)]
    with _executor(args) as executor, Store(_store_root(args, task)) as store:
        evaluator = Evaluator(task, executor)
        designs = baselines.baseline_designs(task, evaluator, cutout)
        with _progress(evaluator.trial_count(len(designs)), "trials") as bar:
            rows = baselines.run_baselines(task, evaluator, store, designs, bar.update)
    args.after_work = _store_remedy(args, store.path)
    table = baselines.baseline_table(rows, variant_names)
    write_text_atomic(out / "baselines.csv", _csv_text(baselines.BASELINE_COLUMNS, table))
    data = baseline_plots.rotation_error_data(rows, variant_names)
    png = plots.figure_png_bytes(baseline_plots.plot_rotation_error(data))
    write_bytes_atomic(out / "plots" / "rotation_error.png", png)
    ranking = baseline_plots.increase_ranking(data)
    html.write_report(
        {
            "title": f"gripopt — {task.name}: finger concepts side by side",
            "summary": [
                ("task", str(task.source)),
                (
                    "trial set",
                    f"{task.uncertainty.generator}, {len(evaluator.trials)} trials "
                    f"({len(variant_names)} variants)",
                ),
            ]
            + [(name, f"{d.family} {d.describe()}") for name, d in designs.items()],
            "images": [
                (
                    "Rotation error after closure (solid) and after motion (dashed), "
                    "median and IQR per variant (SMS paper, Fig. 7)",
                    png,
                )
            ],
            "tables": [
                ("Concepts × variants", baselines.BASELINE_COLUMNS, table),
                (
                    "Mean increase of the median rotation error, closure → motion",
                    ("concept", "increase (deg)"),
                    [[name, f"{value:.2f}"] for name, value in ranking],
                ),
            ],
            "reproduce": f"gripopt baselines {args.task} --out {args.out}",
        },
        out / "report.html",
    )
    for name, d in designs.items():
        print(f"{name:12s} {d.family} {d.describe()}")
    print(" | ".join(baselines.BASELINE_COLUMNS))
    for row in table:
        print(" | ".join(str(c) for c in row))
    print(
        "increase closure -> motion (deg, mean over variants): "
        + ", ".join(f"{n} {v:.2f}" for n, v in ranking)
    )
    print(f"wrote {out / 'report.html'}")
    return 0


def _csv_text(columns, rows) -> str:
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows(rows)
    return buffer.getvalue()


# ---------------------------------------------------------------------------------------
# plan


def add_plan(subparsers) -> None:
    parser = _command(
        subparsers,
        "plan",
        help="propose grasps of a part (a task, a mesh or a URDF) and rank them",
        description="Plan parallel-jaw grasps of a part (the fast automated finger design "
        "method's sampling: PCA volume, grid at the robot's repeatability, contact-normal "
        "quality, robustness under pose noise, diversity) and write them as task-file "
        "'grasp:' fragments. A task file plans with its gripper and fingers; a mesh "
        "(STL/OBJ/PLY) or a URDF (its collision mesh and scale) with gripopt's default "
        "gripper.",
        epilog="examples:\n  gripopt plan tasks/magnet.yaml --plot grasps.png\n"
        "  gripopt plan part.stl --units mm --top 3 --out grasps.yaml\n"
        "  gripopt plan duck.urdf --support table",
    )
    parser.add_argument("part", help="task file (.yaml), mesh file or URDF")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a task field (task files only)",
    )
    parser.add_argument(
        "--units", choices=("mm", "m"), default=None,
        help="units of a mesh file (default m: STL carries no unit; most CAD exports are mm)",
    )
    parser.add_argument("--scale", type=float, default=None, help="factor from file units to m")
    parser.add_argument(
        "--support",
        choices=("none", "table"),
        default="none",
        help="for a mesh or URDF: the part lies on a table (its +z up)",
    )
    parser.add_argument("--top", type=int, default=5, help="grasps to keep (default 5)")
    parser.add_argument("--out", default=None, help="write the grasps as YAML")
    parser.add_argument("--plot", default=None, help="write a picture of the top grasps (PNG)")
    parser.set_defaults(run=run_plan)


def run_plan(args) -> int:
    import yaml

    from gripopt.common.files import MAX_MESH_BYTES, input_file_problem
    from gripopt.common.perturb import make_rng
    from gripopt.planning import grasps as plan
    from gripopt.task import Gripper, TaskError, integer, load_task, option_value, quantity

    option_value("--top", args.top, integer(5, 1, 1000))
    if args.scale is not None:
        option_value(
            "--scale", args.scale, quantity("dimensionless", 1.0, 0.0, 1e6, lower_open=True)
        )
    out_path = _output_file(args.out, "--out")
    plot_path = _output_file(args.plot, "--plot")
    path = Path(args.part)
    if path.suffix.lower() in (".yaml", ".yml"):
        task = load_task(path, args.overrides)
        mesh = plan.part_mesh(task)
        grasps = plan.plan_for_task(task, top_k=args.top)
        gripper, width = task.gripper, task.design.B
    else:
        problem = "not found" if not path.exists() else input_file_problem(path, MAX_MESH_BYTES)
        if problem:
            raise UserError(f"{path}: part file {problem}")
        try:
            mesh = plan.load_part(path, units=args.units, scale=args.scale)
        except ValueError as error:
            raise TaskError(str(error)) from None
        except OSError as error:  # e.g. a mesh named by a URDF, unreadable
            raise TaskError(f"{path}: {error}") from None
        gripper, width = Gripper(), 0.025
        grasps = plan.plan_grasps(
            mesh,
            stroke=gripper.stroke,
            finger_width=width,
            finger_length=gripper.finger_length,
            finger_thickness=gripper.finger_thickness,
            tcp_offset=gripper.tcp_offset,
            support=args.support == "table",
            top_k=args.top,
            rng=make_rng(0),
        )
    print(
        f"{len(grasps)} grasps of {path.name} from {grasps.n_feasible} feasible of "
        f"{grasps.n_candidates} candidates; design process time {grasps.planning_time:.2f} s"
    )
    for rank, grasp in enumerate(grasps, start=1):
        fragment = grasp.to_fragment()
        print(
            f"{rank}. score {grasp.score:.3f} (quality {grasp.quality:.3f}, robust "
            f"{grasp.robust_quality:.3f}), width {grasp.width * 1e3:.1f} mm, position "
            f"[{', '.join(fragment['position'])}], rotation [{', '.join(fragment['rotation'])}]"
        )
    if not grasps:
        raise UserError(
            f"no feasible grasp of {path.name} for a {gripper.stroke * 1e3:g} mm "
            "stroke; check the part's units and the gripper's stroke"
        )
    if args.out:
        document = {
            "grasps": [
                {"rank": i + 1, "score": round(g.score, 4), "grasp": g.to_fragment()}
                for i, g in enumerate(grasps)
            ]
        }
        header = "# Ranked grasps from gripopt plan; copy one 'grasp:' block into a task file.\n"
        write_text_atomic(out_path, header + yaml.safe_dump(document, sort_keys=False))
        print(f"wrote {args.out}")
    if args.plot:
        from gripopt.report import grasps as grasp_plots
        from gripopt.report import plots

        data = grasp_plots.grasps_data(
            mesh,
            list(grasps),
            finger_width=width,
            finger_length=gripper.finger_length,
            tcp_offset=gripper.tcp_offset,
        )
        write_bytes_atomic(plot_path, plots.figure_png_bytes(grasp_plots.plot_grasps(data)))
        print(f"wrote {args.plot}")
    return 0


# ---------------------------------------------------------------------------------------
# runs, report


def add_runs(subparsers) -> None:
    parser = _command(
        subparsers,
        "runs",
        help="list the runs in the store",
        epilog="example: gripopt runs --out results",
    )
    parser.add_argument("--out", default="results", help="output root holding gripopt.sqlite")
    parser.set_defaults(run=run_runs)


def run_runs(args) -> int:
    from gripopt.search.store import FILE_NAME, Store

    path = Path(args.out) / FILE_NAME
    if not path.is_file():
        raise UserError(f"no store at {path}: run 'gripopt optimize' first or pass --out")
    with Store(path) as store:
        runs = store.runs()
    if not runs:
        print("no runs")
        return 0
    print(
        f"{'task':<16} {'date (UTC)':<20} {'method':<12} {'status':<11} {'best f':>7}"
        "  run directory"
    )
    for run in runs:
        best = run.get("best_objective")
        shown = f"{best:7.4f}" if isinstance(best, (int, float)) else "      -"
        print(
            f"{run['task']:<16} {run['date'][:19]:<20} {run['method']:<12} "
            f"{run['status']:<11} {shown}  {run['run_dir']}"
        )
    return 0


def add_report(subparsers) -> None:
    parser = _command(
        subparsers,
        "report",
        help="rebuild a run's report, plots and files from the store",
        epilog="example: gripopt report results/magnet/20261213T040000Z-1a2b3c4d",
    )
    parser.add_argument("run_dir", help="the run directory")
    _add_units_argument(parser)
    parser.set_defaults(run=run_report)


def run_report(args) -> int:
    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evaluation.parallel import Executor
    from gripopt.jobs.optimize import RESOLVED_TASK, write_outputs
    from gripopt.search.store import FILE_NAME, Store
    from gripopt.task import load_task

    run_dir = Path(args.run_dir).resolve()
    store_path = run_dir.parent.parent / FILE_NAME
    if not store_path.is_file() or not (run_dir / RESOLVED_TASK).is_file():
        raise UserError(
            f"{run_dir} is not a run directory (expected {RESOLVED_TASK} in it and {store_path})"
        )
    with Store(store_path) as store:
        run = next((r for r in store.runs() if Path(r["run_dir"]) == run_dir), None)
        if run is None:
            raise UserError(f"the store {store_path} has no run with directory {run_dir}")
        task = load_task(run_dir / RESOLVED_TASK)
        with Executor(n_jobs=1) as executor:
            write_outputs(store, run["run_id"], task, Evaluator(task, executor), units=args.units)
    print(f"rebuilt {run_dir}/report.html")
    return 0

# ---------------------------------------------------------------------------------------
# crosscheck


def add_crosscheck(subparsers) -> None:
    parser = _command(
        subparsers,
        "crosscheck",
        help="run the same trials on pybullet and MuJoCo and compare the verdicts",
        description="Evaluate designs on both engines with one trial set: per design the "
        "confusion matrix of the outcomes, agreement and Cohen's kappa, final-pose and "
        "rotation-error differences, every index and f side by side; with --slice the "
        "objective along that variable's slice on both engines and its rank correlation. "
        "Writes report.html and plots/ to --out.",
        epilog="example: gripopt crosscheck tasks/magnet.yaml --design d=7.5mm "
        "--trials 20 --slice d --out crosscheck/",
    )
    _add_task_arguments(parser)
    parser.add_argument(
        "--design",
        action="append",
        default=None,
        help="design values, e.g. d=1mm,w=2.4mm, or a best.yaml (repeatable; default: "
        "the task's design)",
    )
    parser.add_argument("--concepts", action="store_true",
                        help="also the finger concepts of 'gripopt baselines' (flat, cutout, "
                        "nominal cut, SMS)")
    parser.add_argument("--trials", type=int, default=None, help="perturbed trials per variant")
    parser.add_argument("--slice", default=None, metavar="VAR",
                        help="also compare f along the slice of this design variable")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--json", default=None, help="write every figure as JSON")
    _add_parallel_arguments(parser)
    parser.set_defaults(run=run_crosscheck)


def _crosscheck_command(args) -> str:
    """The command line that reproduces this crosscheck."""
    parts = ["gripopt crosscheck", args.task, *(f"--set {o}" for o in args.overrides)]
    parts += [f"--design {d}" for d in args.design or ()]
    if args.concepts:
        parts.append("--concepts")
    if args.trials is not None:
        parts.append(f"--trials {args.trials}")
    if args.slice is not None:
        parts.append(f"--slice {args.slice}")
    return " ".join([*parts, f"--out {args.out}"])


def run_crosscheck(args) -> int:
    from gripopt.evaluation.quality import TRIAL_STATUSES
    from gripopt.evidence.crosscheck import ENGINE_PAIR, crosscheck
    from gripopt.report import crosscheck_plots, html, plots
    from gripopt.task import DESIGN_VARIABLES, parse_design_values

    task = _load(args)
    if args.trials is not None and args.trials < 1:
        raise UserError(f"--trials must be at least 1; got {args.trials}")
    designs = [parse_design_values(d, task) for d in args.design or ()]
    if not designs and not args.concepts:
        designs = [task.design]
    out = Path(args.out)
    _check_writable(out)
    with _executor(args) as executor:
        try:
            result = crosscheck(task, designs, executor, n_trials=args.trials,
                                slice_variable=args.slice, with_concepts=args.concepts)
        except ValueError as error:
            raise UserError(str(error)) from None
    rows = []
    for item in result.designs:
        a, b = (item.evaluations[engine] for engine in ENGINE_PAIR)
        label = f"{item.design.family} {item.design.describe()}"
        print(f"design: {label}")
        print(f"  trials {int(item.confusion.sum())}: agreement {item.agreement:.3f}, "
              f"kappa {item.kappa:.3f}, held-or-lost agreement {item.held_agreement:.3f}; "
              f"final pose difference median "
              f"{item.position_difference[0] * 1e3:.3f} mm, p95 "
              f"{item.position_difference[1] * 1e3:.3f} mm; rotation median "
              f"{math.degrees(item.rotation_difference[0]):.2f} deg, p95 "
              f"{math.degrees(item.rotation_difference[1]):.2f} deg")
        print("  index    pybullet   mujoco")
        for key in (*a.indices, "f"):
            va = a.objective if key == "f" else a.indices[key]
            vb = b.objective if key == "f" else b.indices[key]
            print(f"  {key:6s} {va:9.3f} {vb:9.3f}")
        rows.append([label, int(item.confusion.sum()), f"{item.agreement:.3f}",
                     f"{item.kappa:.3f}", f"{item.held_agreement:.3f}",
                     f"{item.position_difference[0] * 1e3:.3f} / "
                     f"{item.position_difference[1] * 1e3:.3f}",
                     f"{math.degrees(item.rotation_difference[0]):.2f} / "
                     f"{math.degrees(item.rotation_difference[1]):.2f}",
                     f"{a.objective:.3f}", f"{b.objective:.3f}"])
    print(f"all designs: agreement {result.total_agreement:.3f}, held-or-lost agreement "
          f"{result.total_held_agreement:.3f}; MuJoCo's wall time per "
          f"trial {result.cost_ratio:.2f}x pybullet's")
    titles = [f"{d.design.describe()}\nagree {d.agreement:.2f}, kappa {d.kappa:.2f}"
              for d in result.designs]
    images = [("Outcomes: pybullet (rows) against MuJoCo (columns)", plots.figure_png_bytes(
        crosscheck_plots.plot_confusion([d.confusion for d in result.designs], titles,
                                        TRIAL_STATUSES)))]
    tables = [("Per design", ["design", "trials", "agreement", "kappa", "held-or-lost agreement",
                              "pose diff median / p95 (mm)", "rotation diff median / p95 (deg)",
                              "f pybullet", "f mujoco"], rows)]
    if result.slice is not None:
        s = result.slice
        unit, factor = plots.display_unit(DESIGN_VARIABLES[s.variable].dimension)
        rho = "n/a" if s.spearman != s.spearman else f"{s.spearman:.3f}"
        print(f"slice {s.variable}: Spearman {rho}; best "
              + ", ".join(f"{e} {v / factor:g} {unit}" for e, v in s.best.items())
              + (" (same grid point)" if s.same_choice else " (different grid points)"))
        images.append((f"Objective along the {s.variable} slice (Spearman {rho})",
                       plots.figure_png_bytes(crosscheck_plots.plot_slice(
                           s.values, s.objective, s.variable, unit, 1 / factor))))
        tables.append((f"Slice of {s.variable}", [f"{s.variable} ({unit})", *ENGINE_PAIR],
                       [[f"{v / factor:g}", *(f"{s.objective[e][i]:.3f}" for e in ENGINE_PAIR)]
                        for i, v in enumerate(s.values)]))
    for i, (_, png) in enumerate(images):
        write_bytes_atomic(out / "plots" / f"crosscheck_{i}.png", png)
    html.write_report(
        {
            "title": f"gripopt — {task.name}: pybullet beside MuJoCo",
            "summary": [
                ("task", str(task.source)),
                ("trials per variant", str(result.n_trials)),
                ("agreement (all designs)", f"{result.total_agreement:.3f}"),
                ("held-or-lost agreement (all designs)", f"{result.total_held_agreement:.3f}"),
                ("MuJoCo / pybullet wall time per trial", f"{result.cost_ratio:.2f}"),
            ],
            "images": images,
            "tables": tables,
            "reproduce": _crosscheck_command(args),
        },
        out / "report.html",
    )
    if args.json:
        write_text_atomic(Path(args.json), json.dumps(result.document(), indent=1) + "\n")
    return 0


# ---------------------------------------------------------------------------------------
# calibrate, measure


def add_calibrate(subparsers) -> None:
    parser = _command(
        subparsers,
        "calibrate",
        help="camera intrinsics and lens distortion from chessboard photographs",
        description="Find the chessboard (or ChArUco board, --charuco) in each photograph, "
        "calibrate the camera (OpenCV) "
        "and write the camera file that 'gripopt measure' reads. Photographs without the "
        "board are left out and named; at least 5 views are needed.",
        epilog="example: gripopt calibrate calib/*.jpg --board 9x6 --square 25mm "
        "--out camera.yaml",
    )
    parser.add_argument("images", nargs="+", help="photographs of the chessboard")
    parser.add_argument(
        "--board", default="9x6", help="inner corners, columns x rows (default 9x6)"
    )
    parser.add_argument("--square", default="25mm", help="side of a square (default 25mm)")
    parser.add_argument(
        "--charuco", default=None, metavar="MARKER", help="a ChArUco board with markers this big"
    )
    parser.add_argument(
        "--dictionary", default="4x4_50", help="the ChArUco board's ArUco dictionary"
    )
    parser.add_argument("--out", required=True, help="camera file to write (YAML)")
    parser.set_defaults(run=run_calibrate)


def run_calibrate(args) -> int:
    from gripopt.camera.calibration import calibrate
    from gripopt.task import spaced_unit

    camera = calibrate(
        args.images,
        board=args.board,
        square=spaced_unit(args.square),
        charuco_marker=None if args.charuco is None else spaced_unit(args.charuco),
        dictionary=args.dictionary,
    )
    for skipped in camera.skipped:
        print(f"warning: {skipped}: the {camera.board} board not found, left out", file=sys.stderr)
    camera.write(args.out)
    print(camera.summary())
    print(f"wrote {args.out}")
    return 0


def add_measure(subparsers) -> None:
    parser = _command(
        subparsers,
        "measure",
        help="measure real grasp trials from photographs into the real trials CSV",
        description="Find the part in the reference photograph and in each trial's "
        "photographs after closure and after motion (an ArUco marker or board, or the "
        "silhouette), compute its position and rotation errors and classify the outcome "
        "with the task's tolerances; write the real trials CSV that 'gripopt compare' "
        "reads (docs/real_trials.md). A trial whose photograph shows no marker is written "
        "with an empty outcome and named here; the exit code is then 2.",
        epilog="example: gripopt measure --camera camera.yaml --marker 20mm "
        "--trials trials.yaml --out real_trials.csv",
    )
    parser.add_argument("--camera", required=True, help="camera file from 'gripopt calibrate'")
    parser.add_argument("--trials", required=True, help="trials file (YAML)")
    parser.add_argument("--out", required=True, help="real trials CSV to write")
    parser.add_argument(
        "--method", default="marker", help="marker (ArUco, default) or silhouette (3-DoF)"
    )
    parser.add_argument("--marker", default="20mm", help="side of a marker (default 20mm)")
    parser.add_argument("--dictionary", default="4x4_50", help="ArUco dictionary (default 4x4_50)")
    parser.add_argument(
        "--board", default=None, help="grid board of markers, columns x rows, e.g. 2x3"
    )
    parser.add_argument(
        "--separation", default=None, help="gap between a board's markers (default marker/4)"
    )
    parser.add_argument(
        "--task", default=None, help="task file for the tolerances (default: the trials file's)"
    )
    parser.set_defaults(run=run_measure)


def run_measure(args) -> int:
    from gripopt.camera.measure import measure
    from gripopt.task import spaced_unit

    result = measure(
        args.trials,
        args.camera,
        marker=spaced_unit(args.marker),
        dictionary=args.dictionary,
        board=args.board,
        separation=None if args.separation is None else spaced_unit(args.separation),
        method=args.method,
        task=args.task,
    )
    result.write(args.out)
    print(result.summary())
    print(f"wrote {args.out}")
    if result.undetermined:
        for trial in result.undetermined:
            print(
                f"gripopt measure: trial {trial.plan.trial_id}: {'; '.join(trial.problems)} — "
                "outcome left empty; fill it in the CSV or set 'outcome:' in the trials file",
                file=sys.stderr,
            )
        return EXIT_USAGE
    return 0


# ---------------------------------------------------------------------------------------
# main


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gripopt",
        description="Design 3D-printable fingers for parallel-jaw grippers by simulation.",
        epilog="example: gripopt optimize tasks/magnet.yaml\n"
        "run 'gripopt COMMAND --help' for the options of a command",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for add in (
        add_optimize,
        add_evaluate,
        add_export,
        add_replay,
        add_sweep,
        add_compare,
        add_calibrate,
        add_measure,
        add_crosscheck,
        add_sms,
        add_baselines,
        add_plan,
        add_bench,
        add_runs,
        add_report,
    ):
        add(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # to repeat the command
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        return args.run(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except OSError as error:
        if error.filename is None:
            raise  # not about a file the user named: a bug or the machine
        if args.debug:
            traceback.print_exc()
        # a file could not be read or written (disk full, permissions, a path removed
        # under us); after the work, the command said where its results are kept
        remedy = getattr(args, "after_work", None)
        print(
            f"gripopt {args.command}: error: cannot use {error.filename} ({error.strerror})"
            + (f"; {remedy}" if remedy else ""),
            file=sys.stderr,
        )
        return EXIT_USAGE
    except Exception as error:
        if not isinstance(error, _user_errors()):
            raise  # a bug, not a user error: the full traceback helps us fix it
        if args.debug:
            traceback.print_exc()
        print(f"gripopt {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
