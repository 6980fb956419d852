"""A second opinion on every verdict: the same trials on pybullet and on MuJoCo.

``crosscheck(task, designs, ...)`` evaluates each design on both engines with the same
trial set (same perturbations, same variants, same classification) and sets the two side
by side: per design the confusion matrix of the trial outcomes, the agreement fraction and
Cohen's κ, the differences of the final poses and rotation errors trial by trial, every
index and f of both engines; along a slice of one design variable the objective of both
engines, their Spearman rank correlation and whether they pick the same grid point.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import spearmanr

from gripopt.evaluation.evaluator import Evaluation, Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.evaluation.quality import TRIAL_STATUSES
from gripopt.evidence.agreement import cohens_kappa
from gripopt.evidence.baselines import baseline_designs
from gripopt.task import Design, Task

ENGINE_PAIR = ("pybullet", "mujoco")


@dataclass(frozen=True)
class DesignCrosscheck:
    """One design's trials on both engines.

    Attributes
    ----------
    design : Design
    confusion : (5, 5) int
        Trials by outcome on pybullet (rows) and on MuJoCo (columns), in the order of
        :data:`gripopt.evaluation.quality.TRIAL_STATUSES`; perturbed trials only.
    agreement : float
        Fraction of trials with the same outcome.
    held_agreement : float
        Fraction of trials both engines hold or both lose (success and misaligned count
        as held): the verdict of S, without the alignment tolerance.
    kappa : float
        Cohen's κ of the two outcome labellings.
    position_difference : (2,) float, m
        Median and 95th percentile of the distance between the engines' final part
        positions (TCP frame), over trials both engines hold.
    rotation_difference : (2,) float, rad
        The same for the angle between the final part orientations.
    rotation_error_difference : (2,) float, rad
        The same for |rotation error (pybullet) - rotation error (MuJoCo)| at the end.
    evaluations : dict of str to Evaluation
        Per engine.
    wall_time : dict of str to float, s
        Simulated trials' total wall time per engine (same trials, same process).
    """

    design: Design
    confusion: np.ndarray
    agreement: float
    held_agreement: float
    kappa: float
    position_difference: tuple[float, float]
    rotation_difference: tuple[float, float]
    rotation_error_difference: tuple[float, float]
    evaluations: dict[str, Evaluation]
    wall_time: dict[str, float]

    def document(self) -> dict:
        """The JSON figures of this design (``gripopt crosscheck --json``)."""
        return {
            "design": {"family": self.design.family, **self.design.values()},
            "n_trials": int(self.confusion.sum()),
            "agreement": self.agreement,
            "held_agreement": self.held_agreement,
            "kappa": self.kappa,
            "confusion": {
                "statuses": list(TRIAL_STATUSES),
                "rows_pybullet_columns_mujoco": self.confusion.tolist(),
            },
            "position_difference_m": {
                "median": self.position_difference[0],
                "p95": self.position_difference[1],
            },
            "rotation_difference_rad": {
                "median": self.rotation_difference[0],
                "p95": self.rotation_difference[1],
            },
            "rotation_error_difference_rad": {
                "median": self.rotation_error_difference[0],
                "p95": self.rotation_error_difference[1],
            },
            "engines": {
                engine: {
                    "indices": {
                        k: (None if math.isnan(v) else v) for k, v in evaluation.indices.items()
                    },
                    "objective": evaluation.objective,
                    "counts": evaluation.counts,
                    "key": evaluation.key,
                    "wall_time_s": self.wall_time[engine],
                }
                for engine, evaluation in self.evaluations.items()
            },
        }


@dataclass(frozen=True)
class SliceCrosscheck:
    """The objective along one design variable's slice on both engines.

    Attributes
    ----------
    variable : str
    values : (n,) float
        Grid of the variable (SI), the others fixed at the first design.
    objective : dict of str to (n,) float
        f per engine.
    spearman : float
        Rank correlation of the two objectives along the slice (NaN if one is constant).
    best : dict of str to float
        The grid value each engine picks (first of equal maxima, as coordinate search).
    """

    variable: str
    values: np.ndarray
    objective: dict[str, np.ndarray]
    spearman: float
    best: dict[str, float]

    @property
    def same_choice(self) -> bool:
        return self.best[ENGINE_PAIR[0]] == self.best[ENGINE_PAIR[1]]

    def document(self) -> dict:
        return {
            "variable": self.variable,
            "values": self.values.tolist(),
            "objective": {engine: f.tolist() for engine, f in self.objective.items()},
            "spearman": None if math.isnan(self.spearman) else self.spearman,
            "best": self.best,
            "same_choice": self.same_choice,
        }


def agreement_of(designs: Sequence[DesignCrosscheck]) -> tuple[int, int]:
    """(trials with the same outcome on both engines, trials) over ``designs``, which may
    come from several tasks: the totals of one crosscheck or of several."""
    confusion = sum((d.confusion for d in designs), np.zeros((1, 1), int))
    return int(np.trace(confusion)), int(confusion.sum())


def held_agreement_of(designs: Sequence[DesignCrosscheck]) -> float:
    """Held-or-lost agreement over every trial of ``designs``."""
    n = [int(d.confusion.sum()) for d in designs]
    return float(np.dot([d.held_agreement for d in designs], n) / max(1, sum(n)))


def cost_ratio_of(designs: Sequence[DesignCrosscheck]) -> float:
    """MuJoCo's wall time per trial over pybullet's, over ``designs`` (one run)."""
    mine = sum(d.wall_time["mujoco"] for d in designs)
    theirs = sum(d.wall_time["pybullet"] for d in designs)
    return mine / theirs if theirs > 0 else math.nan


@dataclass(frozen=True)
class Totals:
    """The figures over every trial of ``designs``: one crosscheck's designs, or those of
    several tasks' crosschecks together."""

    designs: tuple[DesignCrosscheck, ...]

    @property
    def total_agreement(self) -> float:
        """Agreement over every trial of every design."""
        same, n = agreement_of(self.designs)
        return same / max(1, n)

    @property
    def total_held_agreement(self) -> float:
        """Held-or-lost agreement over every trial of every design."""
        return held_agreement_of(self.designs)

    @property
    def cost_ratio(self) -> float:
        """MuJoCo's wall time per trial over pybullet's, all designs, one run."""
        return cost_ratio_of(self.designs)


@dataclass(frozen=True)
class Crosscheck(Totals):
    """The crosscheck of one task: its designs (with their :class:`Totals`), the slice and
    the trials per variant."""

    slice: SliceCrosscheck | None
    n_trials: int

    def document(self) -> dict:
        return {
            "n_trials": self.n_trials,
            "total_agreement": self.total_agreement,
            "total_held_agreement": self.total_held_agreement,
            "cost_ratio_mujoco_over_pybullet": self.cost_ratio,
            "designs": [d.document() for d in self.designs],
            "slice": None if self.slice is None else self.slice.document(),
        }


def confusion_matrix(labels_a: Sequence[str], labels_b: Sequence[str]) -> np.ndarray:
    """(5, 5) counts of (a, b) outcome pairs in the order of ``TRIAL_STATUSES``."""
    index = {status: i for i, status in enumerate(TRIAL_STATUSES)}
    matrix = np.zeros((len(TRIAL_STATUSES),) * 2, dtype=int)
    for a, b in zip(labels_a, labels_b, strict=True):
        matrix[index[a], index[b]] += 1
    return matrix


def _median_p95(values: Sequence[float]) -> tuple[float, float]:
    if len(values) == 0:
        return (math.nan, math.nan)
    return (float(np.median(values)), float(np.percentile(values, 95)))


def compare_evaluations(design: Design, evaluations: dict[str, Evaluation]) -> DesignCrosscheck:
    """Set one design's evaluations on the two engines side by side, trial by trial."""
    a, b = (evaluations[engine] for engine in ENGINE_PAIR)
    records_a = [r for r in a.records if not r.is_reference]
    records_b = [r for r in b.records if not r.is_reference]
    if [r.index for r in records_a] != [r.index for r in records_b]:
        raise ValueError("the two engines' evaluations are not on the same trial set")
    labels_a = [r.status for r in records_a]
    labels_b = [r.status for r in records_b]
    positions, rotations, errors = [], [], []
    held = ("success", "misaligned")
    for ra, rb in zip(records_a, records_b):
        if ra.status in held and rb.status in held:
            pa, pb = np.asarray(ra.pose_after_motion), np.asarray(rb.pose_after_motion)
            positions.append(float(np.linalg.norm(pa[:3] - pb[:3])))
            turn = Rotation.from_quat(pa[3:]) * Rotation.from_quat(pb[3:]).inv()
            rotations.append(float(turn.magnitude()))
            errors.append(abs(ra.rotation_error_motion - rb.rotation_error_motion))
    matrix = confusion_matrix(labels_a, labels_b)
    return DesignCrosscheck(
        design=design,
        confusion=matrix,
        agreement=float(np.trace(matrix) / max(1, matrix.sum())),
        held_agreement=float(
            np.mean([(x in held) == (y in held) for x, y in zip(labels_a, labels_b)])
        )
        if labels_a
        else math.nan,
        kappa=float(cohens_kappa(labels_a, labels_b, TRIAL_STATUSES)),
        position_difference=_median_p95(positions),
        rotation_difference=_median_p95(rotations),
        rotation_error_difference=_median_p95(errors),
        evaluations=dict(evaluations),
        wall_time={
            engine: float(sum(r.wall_time for r in evaluations[engine].records))
            for engine in ENGINE_PAIR
        },
    )


def slice_designs(task: Task, design: Design, variable: str) -> tuple[np.ndarray, list[Design]]:
    """The coordinate-search slice of ``variable`` through ``design``: the task's bounds,
    ``optimizer.n_points`` grid points (``numpy.linspace``), the others fixed."""
    bounds = {bound.name: bound for bound in task.free}
    if variable not in bounds:
        free = ", ".join(bounds) or "none"
        raise ValueError(
            f"--slice {variable!r}: not a free design variable of the task (free: {free})"
        )
    bound = bounds[variable]
    values = np.linspace(bound.lower, bound.upper, task.optimizer.n_points)
    return values, [dataclasses.replace(design, **{variable: float(v)}) for v in values]


def crosscheck(
    task: Task,
    designs: Sequence[Design],
    executor: Executor,
    n_trials: int | None = None,
    slice_variable: str | None = None,
    progress: Callable[[int], None] | None = None,
    with_concepts: bool = False,
) -> Crosscheck:
    """Evaluate ``designs`` (and the slice of ``slice_variable`` through the first) on
    both engines with one trial set and compare them.

    Parameters
    ----------
    task : Task
    designs : sequence of Design
        At least one.
    executor : Executor
        Where the trials run (both engines, the same workers).
    n_trials : int or None
        Perturbed trials per variant (default: the task's).
    slice_variable : str or None
        A free design variable: also compare f along its slice.
    progress : callable or None
        Called with the number of trials finished.
    with_concepts : bool
        Also the finger concepts of ``gripopt baselines`` (flat, cutout, nominal cut and
        SMS where the task has SMS settings), after ``designs``.

    Returns
    -------
    Crosscheck
    """
    evaluators = {
        engine: Evaluator(task, executor, n_trials=n_trials, engine=engine)
        for engine in ENGINE_PAIR
    }
    if with_concepts:
        concepts = baseline_designs(task, evaluators[ENGINE_PAIR[0]]).values()
        designs = [*designs, *(c for c in concepts if c not in designs)]
    if not designs:
        raise ValueError("crosscheck needs at least one design")
    slice_values, slice_list = (None, [])
    if slice_variable is not None:
        slice_values, slice_list = slice_designs(task, designs[0], slice_variable)
    every = [*designs, *slice_list]
    evaluated = {
        engine: evaluator.evaluate_many(every, progress) for engine, evaluator in evaluators.items()
    }
    results = tuple(
        compare_evaluations(design, {engine: evaluated[engine][i] for engine in ENGINE_PAIR})
        for i, design in enumerate(designs)
    )
    slice_result = None
    if slice_variable is not None:
        start = len(designs)
        objective = {
            engine: np.array([e.objective for e in evaluated[engine][start:]])
            for engine in ENGINE_PAIR
        }
        a, b = (objective[engine] for engine in ENGINE_PAIR)
        rho = math.nan
        if np.ptp(a) > 0 and np.ptp(b) > 0:
            rho = float(spearmanr(a, b).statistic)
        slice_result = SliceCrosscheck(
            variable=slice_variable,
            values=np.asarray(slice_values),
            objective=objective,
            spearman=rho,
            best={
                engine: float(slice_values[int(np.argmax(objective[engine]))])
                for engine in ENGINE_PAIR
            },
        )
    return Crosscheck(
        designs=results, slice=slice_result, n_trials=evaluators[ENGINE_PAIR[0]].n_samples
    )
