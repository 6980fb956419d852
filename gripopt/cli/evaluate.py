"""``gripopt evaluate``: one design's trial set, outcomes and quality indices."""

from __future__ import annotations

import json
import time

from gripopt.cli._common import (
    add_command,
    add_design_argument,
    add_engine_argument,
    add_parallel_arguments,
    add_task_arguments,
    design_from_args,
    executor_from_args,
    index_table,
    output_file,
    progress_bar,
    task_from_args,
    trial_options,
)
from gripopt.jobs._base import warn_limits, write_or_rescue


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
    add_parallel_arguments(parser)
    parser.add_argument("--json", default=None, help="write the evaluation as JSON")
    parser.add_argument("--trials-csv", default=None, help="write one row per trial")
    parser.set_defaults(run=run_evaluate)


def run_evaluate(args) -> int:
    from gripopt.evaluation.evaluator import Evaluator, trials_csv
    from gripopt.evaluation.fingers import FingerBuilder

    trial_options(args)
    json_path = output_file(args.json, "--json")
    csv_path = output_file(args.trials_csv, "--trials-csv")
    task = task_from_args(args)
    builder = FingerBuilder(task)
    design = design_from_args(args, task, builder)
    start = time.perf_counter()
    with executor_from_args(args) as executor:
        evaluator = Evaluator(
            task,
            executor,
            n_trials=args.trials,
            seed=args.seed,
            with_robustness=args.robustness,
            fingers=builder,
        )
        warn_limits(evaluator, design)
        with progress_bar(evaluator.trial_count(), "trials") as bar:
            evaluation = evaluator.evaluate(design, progress=bar.update)
    wall = time.perf_counter() - start
    print(f"design: {design.family} {design.describe()}")
    print(
        f"trials: {evaluation.n_trials} perturbed (+{len(evaluator.parts)} reference), "
        f"seed {evaluation.seed}, {wall:.1f} s"
    )
    print("outcomes: " + ", ".join(f"{k} {v}" for k, v in evaluation.counts.items()))
    print(index_table(evaluation, task.objective.weights.as_dict()))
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
        write_or_rescue(path, text, flag)
    return 0

