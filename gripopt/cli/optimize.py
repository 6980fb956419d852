"""``gripopt optimize``: the main job, a search of the design space."""

from __future__ import annotations

import math
import sys
import time

from gripopt.cli._common import (
    ProgressLines,
    add_command,
    add_engine_argument,
    add_task_arguments,
    add_units_argument,
    add_worker_arguments,
)
from gripopt.cli._job import call_job


def add_optimize(subparsers) -> None:
    parser = add_command(
        subparsers,
        "optimize",
        help="search the design space and write the best fingers with their evidence",
        description="Search the free design variables of the task's finger family on one "
        "trial set and write OUT/<task>/<run-id>/: the best fingers (STL, URDF), best.yaml, "
        "history.csv, plots/slices.png and report.html. Evaluations are kept in "
        "OUT/gripopt.sqlite: a design evaluated before costs nothing, and an interrupted "
        "run (Ctrl-C) continues with --resume.",
        epilog="examples:\n  gripopt optimize tasks/magnet.yaml\n"
        "  gripopt optimize tasks/magnet.yaml --method coordinate --jobs 2\n"
        "  gripopt optimize tasks/magnet.yaml --set optimizer.budget=2000\n"
        "  gripopt optimize tasks/magnet.yaml --resume",
    )
    add_task_arguments(parser)
    add_engine_argument(parser)
    parser.add_argument("--out", default=None, help="output root (default: the task's output)")
    parser.add_argument(
        "--method",
        default=None,
        help="auto (the default: screen, race, refine, ties) | coordinate | nelder-mead | "
        "differential-evolution",
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue the last interrupted run of this task"
    )
    add_worker_arguments(parser)
    add_units_argument(parser)
    parser.set_defaults(run=run_optimize)


def run_optimize(args) -> int:
    from gripopt.jobs.optimize import optimize

    display = _SearchProgress()
    try:
        result = call_job(
            optimize,
            args,
            args.task,
            progress=display,
            on_point=display.point,
            on_leader=display.leader,
            on_trials=display.trials,
        )
        display.finish()
    finally:
        display.close()
    print(result.summary())
    if result.status == "interrupted":
        print(f"interrupted; continue with: {result.resume_command}", file=sys.stderr)
        return 130
    return 0


class _SearchProgress:
    """The search's progress on stderr: on a terminal a bar of the evaluations with the
    best f so far; elsewhere one line per slice / simplex step / generation (a new stage
    marks the previous one finished: its trials are all simulated by then).

    The best f is that of the points on the most trials seen so far: the auto search's
    screen on 5 trials scores some designs higher than any will score on the whole set
    (the maximum of many noisy estimates), so it is named with its trials until points on
    the whole set come."""

    #: s between two lines of trials simulated within one batch (no terminal).
    TRIAL_LINE_INTERVAL = 10.0

    def __init__(self):
        self.is_terminal = sys.stderr.isatty()
        self.bar, self.shown = None, 0
        self.stage, self.best_f, self.n_trials, self.stage_end = None, -1.0, 0, 0.0
        self.best_level = 0.0  # trials per variant of best_f's points (inf: the whole set)
        self.start = self.last_line = time.perf_counter()
        self.simulated = 0

    def _see(self, point) -> None:
        n_trials = getattr(point, "n_trials", None)
        level = math.inf if n_trials is None else float(n_trials)
        if level > self.best_level:
            self.best_level, self.best_f = level, point.objective
        elif level == self.best_level:
            self.best_f = max(self.best_f, point.objective)

    def _best_text(self) -> str:
        on = "" if self.best_level == math.inf else f" on {int(self.best_level)} trials"
        return f"{self.best_f:.3f}{on}"

    def __call__(self, what: str, done: int, total: int) -> None:
        if self.bar is None:
            if self.is_terminal:
                from tqdm import tqdm

                self.bar = tqdm(
                    total=total, desc="evaluations", unit="design", file=sys.stderr, leave=False
                )
            else:
                self.bar = ProgressLines(total, "evaluations")
        if self.is_terminal:
            self.bar.update(done - self.shown)
        else:
            self.bar.done = done
        self.shown = done

    def point(self, point, n_trials: int) -> None:
        if self.is_terminal:
            self._see(point)
            if self.bar is not None:
                self.bar.set_postfix(best_f=self._best_text())
            return
        if self.stage is not None and point.stage != self.stage:
            self._stage_line()
        self.stage = point.stage
        self._see(point)
        self.n_trials = n_trials
        # The stage's line is printed when the next stage's first point comes, after that
        # stage's trials: it is dated by its own last point.
        self.stage_end = time.perf_counter()

    def leader(self, point, interval, trials_used: int, budget: int) -> None:
        """The auto search's leader after a step of the race, and the budget used."""
        low, high = interval
        text = (
            f"leader f {point.objective:.3f} [{low:.3f}, {high:.3f}] on "
            f"{point.n_trials} trials, {trials_used}/{budget} trials of the budget"
        )
        if self.is_terminal:
            if self.bar is not None:
                self.bar.set_postfix_str(text)
            return
        if self.bar is not None:
            self.bar.line(f" ({text})")

    def trials(self, n: int) -> None:
        """``n`` more trials simulated: within a long batch of designs (a part-shaped
        task's screen can take minutes), a line every ``TRIAL_LINE_INTERVAL`` s."""
        self.simulated += n
        now = time.perf_counter()
        if self.is_terminal or now - self.last_line < self.TRIAL_LINE_INTERVAL:
            return
        self.last_line = now
        print(
            f"trials: {self.simulated} simulated, {now - self.start:.0f} s",
            file=sys.stderr,
            flush=True,
        )

    def _stage_line(self) -> None:
        self.last_line = time.perf_counter()
        self.bar.line(
            f" after {self.stage}, {self.n_trials} trials, best f {self._best_text()}",
            at=self.stage_end,
        )

    def finish(self) -> None:
        """The last stage's line, once the run is done."""
        if not self.is_terminal and self.stage is not None:
            self._stage_line()

    def close(self) -> None:
        if self.is_terminal and self.bar is not None:
            self.bar.close()
