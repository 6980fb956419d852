"""``gripopt sweep`` and ``gripopt compare``: offset sweeps and simulation beside real trials."""

from __future__ import annotations

from pathlib import Path

from gripopt.cli._common import (
    add_command,
    add_design_argument,
    add_engine_argument,
    add_output_arguments,
    add_parallel_arguments,
    add_task_arguments,
    design_from_args,
    simulated_sweep,
    store_remedy,
    store_root,
    task_from_args,
)
from gripopt.common.files import write_bytes_atomic, write_text_atomic
from gripopt.jobs._base import check_writable


def add_sweep(subparsers) -> None:
    parser = add_command(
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
    add_task_arguments(parser)
    add_engine_argument(parser)
    parser.add_argument(
        "--axes", default=None,
        help="axes to sweep, e.g. y,z,Rx (default: the axes the task's uncertainty perturbs)",
    )
    parser.add_argument(
        "--range", default=None, help="half-range: 3mm (all linear axes) or z=3mm,Rx=10deg"
    )
    parser.add_argument("--step", default=None, help="offset step, same syntax as --range")
    add_design_argument(parser)
    add_output_arguments(parser)
    add_parallel_arguments(parser)
    parser.set_defaults(run=run_sweep)


def run_sweep(args) -> int:
    from gripopt.evaluation.fingers import FingerBuilder
    from gripopt.evidence import sim_vs_real as compare
    from gripopt.evidence import sweeps as evidence

    task = task_from_args(args)
    builder = FingerBuilder(task)
    design = design_from_args(args, task, builder)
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
    check_writable(out)
    outcome = simulated_sweep(args, task, design, trials, builder)
    args.after_work = store_remedy(args, store_root(args, task))
    evidence.write_sweep(outcome, out, f"{task.name}: {design.family} {design.describe()}")
    print(f"design: {design.family} {design.describe()}")
    print(f"{len(trials)} trials ({outcome.n_simulated} simulated, the rest from the store)")
    print(f"wrote {out / 'sweep.csv'} and {out / 'plots' / 'sweep.png'}")
    return 0


def add_compare(subparsers) -> None:
    parser = add_command(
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
    add_task_arguments(parser)
    add_engine_argument(parser)
    parser.add_argument("--real", required=True, help="CSV file of real trials")
    add_design_argument(parser)
    add_output_arguments(parser)
    add_parallel_arguments(parser)
    parser.set_defaults(run=run_compare)


def run_compare(args) -> int:
    from gripopt.evaluation.fingers import FingerBuilder
    from gripopt.evidence import sim_vs_real as compare
    from gripopt.evidence import sweeps as evidence
    from gripopt.report import html, plots, sweeps

    real = compare.read_real_trials(args.real)
    out = Path(args.out)
    check_writable(out)
    task = task_from_args(args)
    builder = FingerBuilder(task)
    design = design_from_args(args, task, builder)
    trials = compare.sweep_trial_set_from_offsets(real.offsets_by_axis())
    outcome = simulated_sweep(args, task, design, trials, builder)
    args.after_work = store_remedy(args, store_root(args, task))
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
