"""The auto search against optuna, cmaes and nevergrad, at one trial budget on one trial set.

Every method searches the task's free design variables on the same trial set (the
task's ``evaluation.seed``) through the project's store, and every method is charged the
same way: a design evaluated on the first k perturbed trials per variant costs
``evaluator.first_trials(k).trial_count(1)`` trials (the whole set:
``evaluator.trial_count(1)``), once per method and fidelity; a design asked for again at
the same fidelity is answered from the store and costs nothing, as in the auto search's
own count. A library method stops before the evaluation that would take it past the
budget; the auto search stops itself (``optimizer.budget``), and its trials are counted
from its history with the same rule. Each method seeds from ``evaluation.seed``.

Methods (``METHODS``):

- ``auto``: ``run_search(method="auto")`` (screen, race on more trials, refine, ties).
  Its wall time ends with the search; the validation of the top designs on a fresh trial
  set that ``run_search`` runs afterwards is timed apart (``validation_s``) and is no
  part of the budget, as no other method validates.
- ``optuna-tpe``, ``optuna-cmaes``: optuna's TPESampler / CmaEsSampler (its defaults:
  mean at the box's centre, sigma 1/6 of the normalized box, population 8 in 4
  variables), each optuna trial one design on the whole trial set.
- ``optuna-tpe-halving``: TPESampler with a SuccessiveHalvingPruner; each optuna trial
  reports f at the auto search's fidelity steps (magnet: the first 5, 10, 20, 40
  perturbed trials) and stops when pruned.
- ``cmaes``: the ``cmaes`` package's CMA in the unit box (population 8, optuna's start),
  each generation one batch.
- ``nevergrad-ngopt``: nevergrad's NGOpt (``num_workers=1``) in the unit box.

The highest f reported is that of a design evaluated on the whole trial set; a design
evaluated only on fewer trials does not count. Each method has a fresh temporary store
by default (so it pays for its own simulations and the wall times compare); ``--store``
shares one. The worker pool is shared and warmed up once, outside every method's time.

    pip install -e ".[bench]"   # optuna, cmaes, nevergrad (the test extra has them too)
    python benchmarks/search_methods.py --out /tmp/search_methods.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import nevergrad as ng
import numpy as np
import optuna
from _repository import add_task_overrides
from cmaes import CMA
from optuna.distributions import FloatDistribution
from optuna.trial import TrialState

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.search.run import (
    DEFAULT_BUDGET_DESIGNS,
    StoredEvaluations,
    fidelity_levels,
    run_search,
)
from gripopt.search.store import Store
from gripopt.task import Task, load_task

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_TASK = ROOT / "tasks" / "magnet.yaml"

METHODS = (
    "auto",
    "optuna-tpe",
    "optuna-cmaes",
    "optuna-tpe-halving",
    "cmaes",
    "nevergrad-ngopt",
)
#: The cmaes package's population (optuna's default in 4 variables, 4 + floor(3 ln 4)).
CMA_POPULATION = 8
#: The cmaes package's start, in the unit box: optuna's CmaEsSampler defaults (the centre,
#: 1/6 of the box), so the two CMA-ES rows differ in how they are driven, not in settings.
CMA_MEAN, CMA_SIGMA = 0.5, 1.0 / 6.0
#: SuccessiveHalvingPruner's reduction factor: the fidelity steps double the trials, so
#: with 2 the pruner's rungs (min_resource x 2^r) fall on the steps; with the auto
#: search's 3 they would fall between them (5, 15, 45) and the last never be reached.
HALVING_REDUCTION = 2
#: A method may ask for at most this many designs per design of the budget (repeats,
#: which cost nothing, included): a sampler that only repeats itself stops there.
MAX_ASKS_PER_DESIGN = 20


class BudgetExhausted(Exception):
    """The next evaluation would take the method past its trial budget."""


class Ledger:
    """One method's evaluations through the store, charged against its trial budget.

    Parameters
    ----------
    task : Task
    evaluator : Evaluator
        On the whole trial set.
    stored : StoredEvaluations
        The method's view of the store.
    budget : int
        Trials the method may use.
    """

    def __init__(
        self, task: Task, evaluator: Evaluator, stored: StoredEvaluations, budget: int
    ) -> None:
        self.task, self.stored, self.budget = task, stored, budget
        self.levels = fidelity_levels(task)
        self.full = self.levels[-1]
        self.fidelities = {k: evaluator.first_trials(k) for k in self.levels}
        self.charged: set[str] = set()  # store keys: the key names the trial set too
        self.trials_used = 0
        self.designs_at = dict.fromkeys(self.levels, 0)
        self.best_f: float | None = None
        self.best_values: dict[str, float] | None = None

    def key(self, values: dict[str, float], n_trials: int) -> str:
        return self.fidelities[n_trials].key(self.task.design.with_values(values))

    def note(
        self,
        values: dict[str, float],
        n_trials: int | None,
        objective: float,
        key: str | None = None,
    ) -> None:
        """Charge a design evaluated at ``n_trials`` (None: the whole set) unless charged
        before, and keep the highest f on the whole set. No budget check: the auto search
        keeps its own."""
        n_trials = self.full if n_trials is None else n_trials
        key = key or self.key(values, n_trials)
        if key not in self.charged:
            self.charged.add(key)
            self.trials_used += self.fidelities[n_trials].trial_count(1)
            self.designs_at[n_trials] += 1
        if n_trials == self.full and (self.best_f is None or objective > self.best_f):
            self.best_f, self.best_values = float(objective), dict(values)

    def evaluate(
        self,
        batch: Sequence[dict[str, float]],
        n_trials: int | None = None,
        *,
        allow_partial: bool = False,
    ) -> list[float]:
        """f of each design of ``batch`` at ``n_trials`` (None: the whole set), one batch
        through the store.

        Raises :class:`BudgetExhausted` when the batch's new designs do not fit in what is
        left of the budget, evaluating nothing; with ``allow_partial`` the longest prefix
        that fits is evaluated (a shorter list back), and only an empty one raises.
        """
        n_trials = self.full if n_trials is None else n_trials
        cost = self.fidelities[n_trials].trial_count(1)
        keys, new = [], set()
        for values in batch:
            key = self.key(values, n_trials)
            if key not in self.charged and key not in new:
                if self.trials_used + (len(new) + 1) * cost > self.budget:
                    break
                new.add(key)
            keys.append(key)
        if not keys or (len(keys) < len(batch) and not allow_partial):
            raise BudgetExhausted
        batch = [dict(values) for values in batch[: len(keys)]]
        results = self.stored.evaluate(self.fidelities[n_trials], batch)
        for values, key, (objective, _) in zip(batch, keys, results):
            self.note(values, n_trials, objective, key)
        return [float(objective) for objective, _ in results]

    def from_unit(self, x: Sequence[float]) -> dict[str, float]:
        """A design (SI) from a point of the unit box, clipped into it."""
        return {
            b.name: b.lower + float(np.clip(u, 0.0, 1.0)) * (b.upper - b.lower)
            for b, u in zip(self.task.free, x)
        }


@dataclass
class Context:
    """What a method runs with: one fresh ledger, evaluator and store per method."""

    task: Task
    evaluator: Evaluator
    store: Store
    root: Path
    ledger: Ledger
    seed: int
    budget_designs: int

    @property
    def max_asks(self) -> int:
        return MAX_ASKS_PER_DESIGN * self.budget_designs * len(self.ledger.levels)

    def distributions(self) -> dict[str, FloatDistribution]:
        return {b.name: FloatDistribution(b.lower, b.upper) for b in self.task.free}


#: A method: runs the search and returns ``stop_reason`` plus anything else for the row;
#: ``wall_time_s`` when it times itself (else the call is timed).
Method = Callable[[Context], dict]


def _auto(c: Context) -> dict:
    events: list[float] = []
    own: dict[str, int] = {}

    def on_point(point) -> None:
        c.ledger.note(point.values, point.n_trials, point.objective)
        events.append(time.perf_counter())

    def on_leader(point, interval, trials_used, budget) -> None:
        own["trials_used"], own["budget"] = trials_used, budget
        events.append(time.perf_counter())

    start = time.perf_counter()
    summary = run_search(
        c.task, c.evaluator, c.store, c.root, method="auto", on_point=on_point, on_leader=on_leader
    )
    end = time.perf_counter()
    # The search ends with its last point or leader (the ties'); validate_top_designs,
    # which run_search runs next, is timed apart.
    search_end = events[-1] if events else end
    validation = summary.validation or {}
    chosen = (validation.get("designs") or [{}])[0]
    return {
        "stop_reason": summary.stop_reason,
        "wall_time_s": search_end - start,
        "validation_s": end - search_end,
        "trials_simulated": summary.n_trials_simulated,
        "own_trials_used": own.get("trials_used"),
        "own_budget": own.get("budget"),
        "chosen_f": None if summary.best_point is None else summary.best_point.objective,
        "chosen_values": None if summary.best_point is None else summary.best_point.values,
        "chosen_f_fresh": chosen.get("f_fresh"),
    }


def _optuna_whole_set(c: Context, sampler: optuna.samplers.BaseSampler) -> dict:
    study = optuna.create_study(direction="maximize", sampler=sampler)
    distributions = c.distributions()
    for _ in range(c.max_asks):
        trial = study.ask(distributions)
        try:
            [objective] = c.ledger.evaluate([trial.params])
        except BudgetExhausted:
            study.tell(trial, state=TrialState.FAIL)
            return {"stop_reason": "budget", "optuna_trials": len(study.trials) - 1}
        study.tell(trial, objective)
    return {"stop_reason": "asks", "optuna_trials": len(study.trials)}


def _optuna_tpe(c: Context) -> dict:
    return _optuna_whole_set(c, optuna.samplers.TPESampler(seed=c.seed))


def _optuna_cmaes(c: Context) -> dict:
    return _optuna_whole_set(c, optuna.samplers.CmaEsSampler(seed=c.seed))


def _optuna_tpe_halving(c: Context) -> dict:
    levels = c.ledger.levels
    pruner = optuna.pruners.SuccessiveHalvingPruner(
        min_resource=levels[0], reduction_factor=HALVING_REDUCTION, min_early_stopping_rate=0
    )
    study = optuna.create_study(
        direction="maximize", pruner=pruner, sampler=optuna.samplers.TPESampler(seed=c.seed)
    )
    distributions = c.distributions()
    for _ in range(c.max_asks):
        trial = study.ask(distributions)
        try:
            for n_trials in levels:
                [objective] = c.ledger.evaluate([trial.params], n_trials)
                if n_trials == levels[-1]:
                    study.tell(trial, objective)
                    break
                trial.report(objective, step=n_trials)
                if trial.should_prune():
                    study.tell(trial, state=TrialState.PRUNED)
                    break
        except BudgetExhausted:
            study.tell(trial, state=TrialState.FAIL)
            break
    else:
        return {"stop_reason": "asks"}
    states = [t.state for t in study.trials]
    return {
        "stop_reason": "budget",
        "optuna_trials": len(states) - 1,
        "optuna_pruned": states.count(TrialState.PRUNED),
        "optuna_complete": states.count(TrialState.COMPLETE),
    }


def _cmaes(c: Context) -> dict:
    n = len(c.task.free)
    optimizer = CMA(
        mean=np.full(n, CMA_MEAN),
        sigma=CMA_SIGMA,
        bounds=np.tile([0.0, 1.0], (n, 1)),
        seed=c.seed,
        population_size=CMA_POPULATION,
    )
    for generation in range(c.max_asks // CMA_POPULATION):
        xs = [optimizer.ask() for _ in range(optimizer.population_size)]
        try:
            # a generation is one batch: both workers busy; the last may fit only in part
            objectives = c.ledger.evaluate([c.ledger.from_unit(x) for x in xs], allow_partial=True)
        except BudgetExhausted:
            return {"stop_reason": "budget", "generations": generation}
        if len(objectives) < len(xs):
            return {
                "stop_reason": "budget",
                "generations": generation + 1,
                "last_generation_evaluated": len(objectives),
            }
        optimizer.tell([(x, -f) for x, f in zip(xs, objectives)])  # CMA minimizes
        if optimizer.should_stop():
            return {"stop_reason": "converged", "generations": generation + 1}
    return {"stop_reason": "asks"}


def _nevergrad(c: Context) -> dict:
    parametrization = ng.p.Array(shape=(len(c.task.free),), lower=0.0, upper=1.0)
    parametrization.random_state = np.random.RandomState(c.seed)
    optimizer = ng.optimizers.NGOpt(
        parametrization=parametrization, budget=c.budget_designs, num_workers=1
    )
    figures = {"stop_reason": "asks", "ngopt_chose": optimizer.optim.name}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(c.max_asks):
            candidate = optimizer.ask()
            try:
                [objective] = c.ledger.evaluate([c.ledger.from_unit(candidate.value)])
            except BudgetExhausted:
                figures["stop_reason"] = "budget"
                break
            optimizer.tell(candidate, -objective)  # nevergrad minimizes
    # A local method that has converged before the budget is spent hands out random points
    # (nevergrad says so with a warning): worth knowing when reading its row.
    figures["random_points_after_convergence"] = sum(
        type(w.message).__name__ == "FinishedUnderlyingOptimizerWarning" for w in caught
    )
    for w in caught:
        if type(w.message).__name__ != "FinishedUnderlyingOptimizerWarning":
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return figures


METHOD_FUNCTIONS: dict[str, Method] = {
    "auto": _auto,
    "optuna-tpe": _optuna_tpe,
    "optuna-cmaes": _optuna_cmaes,
    "optuna-tpe-halving": _optuna_tpe_halving,
    "cmaes": _cmaes,
    "nevergrad-ngopt": _nevergrad,
}

LIBRARIES = {
    "auto": "gripopt",
    "optuna-tpe": "optuna",
    "optuna-cmaes": "optuna",
    "optuna-tpe-halving": "optuna",
    "cmaes": "cmaes",
    "nevergrad-ngopt": "nevergrad",
}


def _warm_up(task: Task, executor: Executor) -> None:
    """Start the workers and their simulators once, so that no method's time holds it:
    the start design on the fewest trials, in a throwaway store."""
    with (
        tempfile.TemporaryDirectory(prefix="search-methods-warm-up-") as scratch,
        Store(Path(scratch)) as store,
    ):
        evaluator = Evaluator(task, executor)
        values = {b.name: getattr(task.design, b.name) for b in task.free}
        StoredEvaluations(task, store).evaluate(
            evaluator.first_trials(fidelity_levels(task)[0]), [values]
        )


def measure(
    task_path: str | Path = DEFAULT_TASK,
    budget_designs: int = DEFAULT_BUDGET_DESIGNS,
    overrides: Sequence[str] = (),
    *,
    store: str | Path | None = None,
    n_jobs: int = 2,
    methods: Sequence[str] = METHODS,
    log: Callable[[str], None] | None = None,
) -> list[dict]:
    """Run each method at the same trial budget on the same trial set.

    Parameters
    ----------
    task_path : str or Path
        The task file.
    budget_designs : int
        The budget in designs' worth of the whole trial set: ``budget_designs *
        evaluator.trial_count(1)`` trials.
    overrides : sequence of str
        ``field=value`` task overrides (``optimizer.budget`` is set from the budget).
    store : str or Path, optional
        A store directory shared by the methods (a repeated design costs the later
        methods no simulation, so their wall times no longer compare); by default each
        method gets a fresh temporary one.
    n_jobs : int
        Worker processes (1: in this process).
    methods : sequence of str
        Names from :data:`METHODS`, in the order run.
    log : callable, optional
        Called with a line per finished method.

    Returns
    -------
    list of dict
        One row per method: ``method``, ``library`` (with version), ``highest_f`` (on
        the whole set; None if no design got there), ``best_values`` (SI),
        ``trials_used``, ``budget_trials``, ``over_budget``, ``designs_at`` (designs
        charged per fidelity, perturbed trials per variant), ``trials_simulated``,
        ``wall_time_s``, ``stop_reason`` and the method's own figures.
    """
    unknown = [m for m in methods if m not in METHOD_FUNCTIONS]
    if unknown:
        raise ValueError(f"unknown methods {unknown}; accepted: {', '.join(METHODS)}")
    budget_designs = int(budget_designs)
    if budget_designs < 1:
        raise ValueError(f"budget_designs must be at least 1; got {budget_designs}")
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # no line per optuna trial
    rows = []
    with Executor(n_jobs=n_jobs) as executor:
        probe = load_task(task_path, list(overrides))
        budget = budget_designs * Evaluator(probe, executor).trial_count(1)
        # the auto search reads its budget from the task; the override wins over any --set
        task = load_task(task_path, [*overrides, f"optimizer.budget={budget}"])
        seed = task.evaluation.seed
        _warm_up(task, executor)
        for name in methods:
            with ExitStack() as stack:
                if store is None:
                    root = Path(
                        stack.enter_context(
                            tempfile.TemporaryDirectory(prefix=f"search-methods-{name}-")
                        )
                    )
                else:
                    root = Path(store)
                method_store = stack.enter_context(Store(root))
                # A fresh evaluator per method: no finger built by another method's search.
                evaluator = Evaluator(task, executor)
                stored = StoredEvaluations(task, method_store)
                ledger = Ledger(task, evaluator, stored, budget)
                context = Context(task, evaluator, method_store, root, ledger, seed, budget_designs)
                start = time.perf_counter()
                figures = METHOD_FUNCTIONS[name](context)
                wall = time.perf_counter() - start
            library = LIBRARIES[name]
            row = {
                "method": name,
                "library": f"{library} {version(library)}",
                "highest_f": ledger.best_f,
                "best_values": ledger.best_values,
                "trials_used": ledger.trials_used,
                "budget_trials": budget,
                "over_budget": ledger.trials_used > budget,
                "designs_at": {str(k): n for k, n in ledger.designs_at.items()},
                "trials_simulated": stored.n_trials_simulated,
                "wall_time_s": wall,
                "seed": seed,
                **figures,
            }
            rows.append(row)
            if log is not None:
                log(
                    f"{name}: f {_format_f(row['highest_f'])}, {row['trials_used']} of "
                    f"{budget} trials, {row['wall_time_s']:.1f} s ({row['stop_reason']})"
                )
    return rows


def _format_f(f: float | None) -> str:
    return "-" if f is None or math.isnan(f) else f"{f:.3f}"


def markdown_table(rows: Sequence[dict]) -> str:
    """Method, highest f on the whole set, trials used (of the budget), wall time; and the
    designs that reached the whole set."""
    lines = [
        "| method | highest f on the whole set | trials used | wall time s "
        "| designs on the whole set |",
        "|---|---:|---:|---:|---:|",
    ]
    for row in rows:
        full = list(row["designs_at"].values())[-1]
        over = " (over the budget)" if row["over_budget"] else ""
        lines.append(
            f"| {row['method']} | {_format_f(row['highest_f'])} | "
            f"{row['trials_used']} / {row['budget_trials']}{over} | "
            f"{row['wall_time_s']:.1f} | {full} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default=str(DEFAULT_TASK), help="task file (the magnet)")
    parser.add_argument(
        "--budget-designs",
        type=int,
        default=DEFAULT_BUDGET_DESIGNS,
        help="budget in designs' worth of the whole trial set",
    )
    add_task_overrides(parser)
    parser.add_argument(
        "--store", help="share this store directory (default: a fresh temporary store per method)"
    )
    parser.add_argument("--out", help="write the rows and settings as JSON here")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    arguments = parser.parse_args(argv)
    rows = measure(
        arguments.task,
        arguments.budget_designs,
        arguments.overrides,
        store=arguments.store,
        n_jobs=arguments.jobs,
        methods=arguments.methods,
        log=lambda line: sys.stderr.write(line + "\n"),
    )
    table = markdown_table(rows)
    sys.stdout.write(table)
    if arguments.out:
        document = {
            "task": str(arguments.task),
            "overrides": arguments.overrides,
            "budget_designs": arguments.budget_designs,
            "store": arguments.store,
            "jobs": arguments.jobs,
            "command": " ".join(["python", *sys.argv]),
            "rows": rows,
            "table": table,
        }
        Path(arguments.out).write_text(json.dumps(document, indent=2) + "\n")


if __name__ == "__main__":
    main()
