"""``replay``: one trial re-simulated and rendered, an animated GIF or PNG frames."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gripopt.jobs._base import (
    JobError,
    JobResult,
    check_trial_options,
    check_writable,
    checked_output_file,
    resolve_task_and_design,
    shared_parameters,
)

__all__ = ["MAX_FRAMES", "ReplayResult", "replay"]

#: Most frames ``replay`` renders (40 is the default; each frame is a render of the scene,
#: docs/performance.md, "Figures behind the code's limits").
MAX_FRAMES = 500


def _scored_status(evaluator, design, trial: int) -> str:
    """The class ``evaluate`` gives trial K: simulated with its variant's reference,
    so held trials read ``success`` or ``misaligned``."""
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


def _is_gif(out) -> bool:
    return Path(out).suffix.lower() == ".gif"


def _checked_out(out) -> Path:
    """``out`` checked before the work: a GIF file, or a directory for PNG frames."""
    if _is_gif(out):
        return checked_output_file(out, "--out")
    return check_writable(Path(out))


@dataclass(frozen=True, repr=False, eq=False)  # frames are arrays
class ReplayResult(JobResult):
    """One rendered trial: its class, perturbation and captioned frames."""

    design: Any  # Design
    trial: int  # index K in the trial set (0 = the unperturbed reference)
    variant: int  # part variant of the trial
    status: str  # the class evaluate gives it: success, misaligned, failure, ...
    delta: np.ndarray  # (6,) perturbation x y z (m), Rx Ry Rz (rad)
    frames: tuple[np.ndarray, ...]  # (h, w, 3) uint8 RGB, captioned
    times: tuple[float, ...]  # s, simulated time of each frame
    phases: tuple[str, ...]  # protocol phase of each frame: closing, lift, hold, motion
    files: tuple[Path, ...] = ()
    out: Path | None = None  # where the frames were written (GIF file or directory)

    @property
    def n_frames(self) -> int:
        """Number of frames rendered (fewer than asked when the trial ends early)."""
        return len(self.frames)

    def write(self, out) -> list[Path]:
        """Write the frames as an animated GIF when ``out`` ends in ``.gif``, else as
        ``frame_000.png``, ... into the directory ``out``; returns the paths."""
        from gripopt.report.animation import write_gif, write_png_frames

        out = _checked_out(out)
        try:
            if _is_gif(out):
                write_gif(list(self.frames), out)
                return [out]
            return [out / name for name in write_png_frames(list(self.frames), out)]
        except OSError as error:
            raise JobError(
                f"cannot write --out {out} ({error.strerror}); replaying the trial again "
                "costs a few seconds: re-run with a writable path"
            ) from None

    def summary(self) -> str:
        lines = [
            f"trial {self.trial}: variant {self.variant}, status {self.status}, perturbation "
            f"x y z = {self.delta[:3] * 1e3} mm, Rx Ry Rz = {np.degrees(self.delta[3:])} deg"
        ]
        if self.out is not None and _is_gif(self.out):
            lines.append(f"wrote {self.out} ({len(self.frames)} frames)")
        elif self.out is not None:
            lines.append(f"wrote {len(self.files)} frames to {self.out}/")
        return "\n".join(lines)

    def tables(self) -> dict[str, list[dict]]:
        return {
            "frames": [
                {"frame": i, "time_s": t, "phase": phase}
                for i, (t, phase) in enumerate(zip(self.times, self.phases))
            ]
        }


@shared_parameters
def replay(
    task,
    trial: int,
    design=None,
    *,
    run=None,
    trials: int | None = None,
    seed: int | None = None,
    frames: int = 40,
    out=None,
    overrides=(),
) -> ReplayResult:
    """Re-simulate trial K of the task's trial set and render it from two viewpoints.

    Parameters
    ----------
    {task}
    trial : int
        Trial index K (0 = the unperturbed reference; the numbering of ``evaluate``'s
        JSON and trials CSV).
    design : Design, str, mapping or None
        As for :func:`gripopt.evaluate`: ``"d=1mm,w=2.4mm"``, a ``best.yaml``, a mapping
        of SI values (m, rad), ``"best"`` or None (the task's design).
    {run}
    trials : int, optional
        Perturbed trials per variant of the trial set (as for evaluate).
    seed : int, optional
        Seed of the trial set (as for evaluate).
    frames : int
        Frames to render, 1 … 500 (each one a render of the scene); fewer come back when the
        trial ends early.
    out : path, optional
        A ``.gif`` file, or a directory for PNG frames; checked before the work.
    overrides : sequence of str
        Task field overrides, e.g. ``["evaluation.hold_time=0.5 s"]``.

    Returns
    -------
    ReplayResult
        The trial's class, perturbation (m, rad) and captioned frames.

    Examples
    --------
    >>> import gripopt
    >>> replayed = gripopt.replay("tasks/magnet.yaml", 3, out="trial3.gif")
    >>> replayed.status, replayed.n_frames
    """
    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evaluation.parallel import Executor
    from gripopt.report.animation import captioned
    from gripopt.sim import render_trial
    from gripopt.task import integer, option_value

    check_trial_options(trials, seed)
    option_value("--frames", frames, integer(40, 1, MAX_FRAMES))
    option_value("--trial", trial, integer(0, 0))
    if out is not None:
        _checked_out(out)
    task, builder, chosen = resolve_task_and_design(task, design, run, overrides)
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor, n_trials=trials, seed=seed, fingers=builder)
        specs = evaluator.specs(chosen)
        if not 0 <= trial < len(specs):
            raise JobError(
                f"--trial must be in 0 … {len(specs) - 1} for this trial set; got {trial}"
            )
        spec = specs[trial]
        status = _scored_status(evaluator, chosen, trial)
        size = max(part.max_radius for part in evaluator.parts)
        moments = []
        rendered = render_trial(
            spec, n_frames=frames, camera_distance=max(0.06, 12 * size), moments=moments
        )
    moments = moments or [(0.0, (0, 0, 0))]
    phases = [_phase(position, spec) for _, position in moments]
    captioned_frames = tuple(
        captioned(frame, f"trial {trial}: {status} | t = {time_:.2f} s | {phase}")
        for frame, (time_, _), phase in zip(rendered, moments, phases)
    )
    n = len(captioned_frames)
    result = ReplayResult(
        design=chosen,
        trial=trial,
        variant=int(evaluator.trials.variants[trial]),
        status=status,
        delta=np.array(evaluator.trials.deltas[trial], dtype=float),
        frames=captioned_frames,
        times=tuple(float(time_) for time_, _ in moments[:n]),
        phases=tuple(phases[:n]),
    )
    if out is None:
        return result
    files = tuple(result.write(out))
    return dataclasses.replace(result, files=files, out=Path(out))
