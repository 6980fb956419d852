"""``gripopt baselines``: standard finger concepts side by side."""

from __future__ import annotations

from pathlib import Path

from gripopt.cli._common import (
    add_command,
    add_engine_argument,
    add_output_arguments,
    add_parallel_arguments,
    add_task_arguments,
    executor_from_args,
    progress_bar,
    store_remedy,
    store_root,
    task_from_args,
)
from gripopt.common.files import write_bytes_atomic, write_text_atomic
from gripopt.jobs._base import check_writable, csv_text


def add_baselines(subparsers) -> None:
    parser = add_command(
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
    add_task_arguments(parser)
    add_engine_argument(parser)
    parser.add_argument(
        "--cutout",
        default=None,
        help="the cutout to compare: d=1mm,w=2.4mm,... or a run's best.yaml",
    )
    add_output_arguments(parser)
    add_parallel_arguments(parser)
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
    check_writable(out)
    task = task_from_args(args)
    cutout = None
    if args.cutout:
        as_cutout = dataclasses.replace(
            task, design=task.design.with_values({}).__class__("cutout", B=task.design.B)
        )
        cutout = parse_design_values(args.cutout, as_cutout, "--cutout")
    variant_names = ["nominal", *(m.path.stem for m in task.variants)]
    with executor_from_args(args) as executor, Store(store_root(args, task)) as store:
        evaluator = Evaluator(task, executor)
        designs = baselines.baseline_designs(task, evaluator, cutout)
        with progress_bar(evaluator.trial_count(len(designs)), "trials") as bar:
            rows = baselines.run_baselines(task, evaluator, store, designs, bar.update)
    args.after_work = store_remedy(args, store.path)
    table = baselines.baseline_table(rows, variant_names)
    write_text_atomic(out / "baselines.csv", csv_text(baselines.BASELINE_COLUMNS, table))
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

