"""``gripopt crosscheck``: the second engine's verdict on the same trials."""

from __future__ import annotations

import json
import math
from pathlib import Path

from gripopt.cli._common import (
    UserError,
    add_command,
    add_parallel_arguments,
    add_task_arguments,
    executor_from_args,
    task_from_args,
)
from gripopt.common.files import write_bytes_atomic, write_text_atomic
from gripopt.jobs._base import check_writable


def add_crosscheck(subparsers) -> None:
    parser = add_command(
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
    add_task_arguments(parser)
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
    add_parallel_arguments(parser)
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

    task = task_from_args(args)
    if args.trials is not None and args.trials < 1:
        raise UserError(f"--trials must be at least 1; got {args.trials}")
    designs = [parse_design_values(d, task) for d in args.design or ()]
    if not designs and not args.concepts:
        designs = [task.design]
    out = Path(args.out)
    check_writable(out)
    with executor_from_args(args) as executor:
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
