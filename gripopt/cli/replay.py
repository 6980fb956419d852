"""``gripopt replay``: one trial rendered as an animated GIF."""

from __future__ import annotations

from pathlib import Path

from gripopt.cli._common import (
    UserError,
    add_command,
    add_design_argument,
    add_task_arguments,
    design_from_args,
    output_file,
    task_from_args,
    trial_options,
)
from gripopt.jobs._base import check_writable

#: Most frames ``replay`` renders (40 is the default; a frame takes about 0.1 s).
MAX_FRAMES = 500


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
    parser = add_command(
        subparsers,
        "replay",
        help="render one trial headless into an animated GIF, to see why a grasp failed",
        description="Re-simulate trial K of the task's trial set (0 = the unperturbed "
        "reference; the numbering of 'evaluate --json' and --trials-csv) and render it "
        "from two viewpoints with pybullet's TinyRenderer.",
        epilog="example: gripopt replay tasks/magnet.yaml --trial 3 --out trial3.gif",
    )
    add_task_arguments(parser)
    parser.add_argument("--trial", type=int, required=True, help="trial index K")
    parser.add_argument("--out", required=True, help="GIF file, or a directory for PNG frames")
    add_design_argument(parser)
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

    trial_options(args)
    option_value("--frames", args.frames, integer(40, 1, MAX_FRAMES))
    option_value("--trial", args.trial, integer(0, 0))
    out = Path(args.out)
    if out.suffix.lower() == ".gif":
        output_file(args.out, "--out")
    else:
        check_writable(out)
    task = task_from_args(args)
    builder = FingerBuilder(task)
    design = design_from_args(args, task, builder)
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
