"""``gripopt bench``: the performance benchmarks."""

from __future__ import annotations

import sys
from pathlib import Path

from gripopt.cli._common import add_command
from gripopt.cli._job import call_job


def add_bench(subparsers) -> None:
    parser = add_command(
        subparsers,
        "bench",
        help="measure simulator throughput, evaluator overhead and the magnet optimization",
        description="Measure side by side in one run: the bare trial loop vs the "
        "evaluator's per-trial cost, trials/s on 1 and 2 workers, the magnet task's "
        "optimization end to end, part-shaped finger trials and the trapezoid's stage 2 "
        "and baselines with and without cruise skipping, and peak memory.",
        epilog="examples:\n  gripopt bench --json bench.json\n"
        "  gripopt bench --stage foreign_part\n"
        "  gripopt bench --stage protocol --protocol 'evaluation.rest_time=20 ms'",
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
    parser.add_argument(
        "--stage",
        action="append",
        default=None,
        metavar="NAME",
        help="run only this stage (repeatable): overhead, throughput, optimization, "
        "planning, sms, part_shaped, part_shaped_end_to_end, engines, foreign_part, search, "
        "protocol",
    )
    parser.add_argument(
        "--protocol",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="a candidate trial protocol (repeatable task overrides, e.g. "
        "'evaluation.rest_time=20 ms'): the protocol stage runs the magnet optimization, "
        "the trapezoid's stage 2 and baselines, the gear's baselines and the six-variable "
        "run with today's protocol and with this one",
    )
    parser.add_argument("--json", default=None, help="write the figures as JSON")
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    parser.set_defaults(run=run_bench)


def run_bench(args) -> int:
    from gripopt.jobs.bench import bench

    result = call_job(
        bench,
        args,
        args.task,
        with_optimization=not args.no_optimization,
        stages=args.stage,
        progress=_stage_lines,
    )
    print(result.summary(markdown=args.markdown))
    return 0


def _stage_lines(stage: str, done: int, total: int) -> None:
    """The benchmark's progress: a line on stderr as each stage starts."""
    if done == 0:
        print(f"… {stage}", file=sys.stderr)
