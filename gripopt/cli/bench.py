"""``gripopt bench``: the performance benchmarks."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from gripopt.cli._common import (
    add_command,
    output_file,
)
from gripopt.jobs._base import write_or_rescue


def add_bench(subparsers) -> None:
    parser = add_command(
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
        default=str(Path(__file__).resolve().parents[2] / "tasks" / "magnet.yaml"),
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
    json_path = output_file(args.json, "--json")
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
        write_or_rescue(json_path, json.dumps(result, indent=1) + "\n", "--json")
    return 0
