"""The ``gripopt`` command: subcommands, each with its arguments and ``run(args) -> int``.

This is the only module that prints. User errors print one clear message and exit 2
without a traceback (``--debug`` shows it).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path

EXIT_USAGE = 2


class UserError(Exception):
    """A problem the user can fix (bad input, missing service): exit 2, no traceback."""


def _user_errors() -> tuple[type[BaseException], ...]:
    from gripopt.geometry.design import FamilyNotAvailable
    from gripopt.parallel import ParallelError
    from gripopt.task import TaskError

    return (UserError, TaskError, ParallelError, FamilyNotAvailable)


# ---------------------------------------------------------------------------------------
# Shared arguments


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


def _add_parallel_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--jobs", type=int, default=None, help="worker processes (default: all cores)"
    )
    parser.add_argument("--backend", default="loky", help="loky (local, default) or dask")
    parser.add_argument("--scheduler", default=None, help="Dask scheduler, e.g. tcp://HOST:8786")


def _load(args):
    from gripopt.task import load_task

    return load_task(args.task, args.overrides)


def _executor(args):
    from gripopt.parallel import Executor

    return Executor(n_jobs=args.jobs, backend=args.backend, scheduler=args.scheduler)


def _write_atomic(path: Path, content: str) -> None:
    """Write a text file so that a crash never leaves it half-written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile("w", dir=path.parent, delete=False, suffix=".tmp") as handle:
        handle.write(content)
    os.replace(handle.name, path)


def _progress(total: int, description: str):
    from tqdm import tqdm

    return tqdm(
        total=total, desc=description, unit="trial", file=sys.stderr, leave=False, disable=None
    )


# ---------------------------------------------------------------------------------------
# export


def add_export(subparsers) -> None:
    parser = subparsers.add_parser(
        "export",
        help="write the task's finger STLs and a gripper URDF",
        description="Write left.stl, right.stl and gripper.urdf for the task's current design.",
        epilog="example: gripopt export tasks/magnet.yaml --out fingers/",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_task_arguments(parser)
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--design", default=None, help="design values, e.g. d=1mm,w=2.4mm")
    parser.set_defaults(run=run_export)


def run_export(args) -> int:
    from gripopt.geometry.design import finger_geometry
    from gripopt.geometry.mesh import write_stl_atomic
    from gripopt.geometry.urdf import gripper_urdf
    from gripopt.task import parse_design_values
    from gripopt.units import format_si

    task = _load(args)
    design = parse_design_values(args.design, task) if args.design else task.design
    geometry = finger_geometry(design, task.gripper, task.finger.cut_position)
    out = Path(args.out)
    _check_writable(out)
    write_stl_atomic(geometry.left, out / "left.stl")
    write_stl_atomic(geometry.right, out / "right.stl")
    _write_atomic(
        out / "gripper.urdf",
        gripper_urdf("left.stl", "right.stl", opening=task.gripper.stroke / 2),
    )
    print(f"design: {design.family} {design.describe()}")
    for side in ("left", "right"):
        print(f"{out / (side + '.stl')}: volume {format_si(geometry.volume, 'volume')}")
    print(f"{out / 'gripper.urdf'}")
    return 0


def _check_writable(directory: Path) -> None:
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
    parser = subparsers.add_parser(
        "evaluate",
        help="simulate the trial set for one design and print its quality indices",
        description="Simulate the task's trial set for its current design (or --design) and "
        "print the outcome counts and the quality indices.",
        epilog="example: gripopt evaluate tasks/magnet.yaml --design "
        "d=1mm,w=2.4mm,alpha1=90deg,alpha2=110deg --json eval.json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_task_arguments(parser)
    parser.add_argument("--design", default=None, help="design values, e.g. d=1mm,w=2.4mm")
    parser.add_argument("--trials", type=int, default=None, help="perturbed trials per variant")
    parser.add_argument("--seed", type=int, default=None, help="seed of the trial set")
    parser.add_argument("--robustness", action="store_true", help="also compute R")
    _add_parallel_arguments(parser)
    parser.add_argument("--json", default=None, help="write the evaluation as JSON")
    parser.add_argument("--trials-csv", default=None, help="write one row per trial")
    parser.set_defaults(run=run_evaluate)


def run_evaluate(args) -> int:
    from gripopt.evaluate import Evaluator
    from gripopt.task import parse_design_values

    task = _load(args)
    if args.trials is not None and args.trials < 1:
        raise UserError(f"--trials must be at least 1; got {args.trials}")
    design = parse_design_values(args.design, task) if args.design else task.design
    start = time.perf_counter()
    with _executor(args) as executor:
        evaluator = Evaluator(
            task, executor, n_trials=args.trials, seed=args.seed, with_robustness=args.robustness
        )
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
    if args.json:
        _write_atomic(Path(args.json), json.dumps(evaluation.document(), indent=1) + "\n")
    if args.trials_csv:
        _write_atomic(Path(args.trials_csv), trials_csv(evaluation.records))
    return 0


def _index_table(evaluation, weights: dict[str, float]) -> str:
    names = {
        "S": "success",
        "C": "coverage",
        "A": "alignment",
        "W": "wrench",
        "R": "robustness",
        "T": "stress",
        "V": "volume",
        "K": "compactness",
    }
    lines = ["index            value   weight  95% interval"]
    for key, label in names.items():
        value = evaluation.indices[key]
        shown = "   n/a" if value != value else f"{value:6.3f}"
        interval = evaluation.intervals.get(key)
        text = f"[{interval[0]:.3f}, {interval[1]:.3f}]" if interval else ""
        lines.append(f"{key} {label:<13} {shown}  {weights[key]:6.3g}  {text}")
    lines.append(f"objective f      {evaluation.objective:6.3f}")
    return "\n".join(lines)


def trials_csv(records) -> str:
    """One row per trial: status, variant, perturbation, rotation errors (SI units)."""
    header = (
        "index,variant,is_reference,status,x_m,y_m,z_m,Rx_rad,Ry_rad,Rz_rad,"
        "rotation_error_close_rad,rotation_error_motion_rad,max_penetration_m"
    )
    rows = [header]
    for r in records:
        values = [
            r.index,
            r.variant,
            int(r.is_reference),
            r.status,
            *r.delta,
            r.rotation_error_close,
            r.rotation_error_motion,
            r.max_penetration,
        ]
        rows.append(",".join(v if isinstance(v, str) else repr(v) for v in values))
    return "\n".join(rows) + "\n"


# ---------------------------------------------------------------------------------------
# optimize


def add_optimize(subparsers) -> None:
    parser = subparsers.add_parser(
        "optimize",
        help="search the design space and write the best fingers with their evidence",
        description="Search the free design variables of the task's finger family.",
        epilog="example: gripopt optimize tasks/magnet.yaml",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_task_arguments(parser)
    _add_parallel_arguments(parser)
    parser.set_defaults(run=run_optimize)


def run_optimize(args) -> int:
    _load(args)  # validate the task first: a bad file is the more useful message
    raise UserError(
        "gripopt optimize is not available yet in this version; use 'gripopt evaluate' "
        "to score one design"
    )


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
    for add in (add_optimize, add_evaluate, add_export):
        add(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        return args.run(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as error:
        if not isinstance(error, _user_errors()):
            raise  # a bug, not a user error: the full traceback helps us fix it
        if args.debug:
            traceback.print_exc()
        print(f"gripopt {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
