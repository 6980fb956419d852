"""``gripopt evaluate``: one design's trial set, outcomes and quality indices."""

from __future__ import annotations

from gripopt.cli._common import (
    TerminalProgress,
    add_command,
    add_design_argument,
    add_engine_argument,
    add_task_arguments,
    add_worker_arguments,
    worker_options,
)


def add_evaluate(subparsers) -> None:
    parser = add_command(
        subparsers,
        "evaluate",
        help="simulate the trial set for one design and print its quality indices",
        description="Simulate the task's trial set for its current design (or --design) and "
        "print the outcome counts and the quality indices.",
        epilog="example: gripopt evaluate tasks/magnet.yaml --design "
        "d=1mm,w=2.4mm,alpha1=90deg,alpha2=110deg --json eval.json",
    )
    add_task_arguments(parser)
    add_engine_argument(parser)
    add_design_argument(parser)
    parser.add_argument("--trials", type=int, default=None, help="perturbed trials per variant")
    parser.add_argument("--seed", type=int, default=None, help="seed of the trial set")
    parser.add_argument("--robustness", action="store_true", help="also compute R")
    add_worker_arguments(parser)
    parser.add_argument("--json", default=None, help="write the evaluation as JSON")
    parser.add_argument("--trials-csv", default=None, help="write one row per trial")
    parser.set_defaults(run=run_evaluate)


def run_evaluate(args) -> int:
    from gripopt.jobs.evaluate import evaluate

    with TerminalProgress() as progress:
        result = evaluate(
            args.task,
            args.design,
            run=args.from_run,
            trials=args.trials,
            seed=args.seed,
            robustness=args.robustness,
            engine=args.engine,
            overrides=args.overrides,
            json=args.json,
            trials_csv=args.trials_csv,
            workers=worker_options(args),
            progress=progress,
        )
    print(result.summary())
    return 0
