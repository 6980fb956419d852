"""``runs`` and ``report``: the runs in a store, and a run's files rebuilt from it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripopt.jobs._base import JobError, JobResult, check_writable

#: The columns of ``RunsResult.tables()["runs"]`` (the store's run rows, without the
#: settings and the best-design document).
RUN_COLUMNS = (
    "run_id",
    "task",
    "date",
    "method",
    "status",
    "best_objective",
    "n_points",
    "run_dir",
    "is_current_code",
)


def is_current_code(run: dict) -> bool:
    """Whether ``run`` was made by this installation's code (its settings' fingerprint,
    ``evaluation.fingerprint``); runs from before fingerprints were recorded are not."""
    from gripopt.evaluation.fingerprint import current_code_fingerprint

    return (run.get("settings") or {}).get("code") == current_code_fingerprint()


@dataclass(frozen=True, repr=False)
class RunsResult(JobResult):
    """The runs in a store, oldest first."""

    store: Path  #: the store file, ``<out>/gripopt.sqlite``
    runs: tuple[dict, ...]  #: each run as the store holds it (``Store.runs()``)

    def summary(self) -> str:
        if not self.runs:
            return "no runs"
        lines = [
            f"{'task':<16} {'date (UTC)':<20} {'method':<12} {'status':<11} {'best f':>7}"
            "  run directory"
        ]
        for run in self.runs:
            best = run.get("best_objective")
            shown = f"{best:7.4f}" if isinstance(best, (int, float)) else "      -"
            mark = "" if is_current_code(run) else " *"
            lines.append(
                f"{run['task']:<16} {run['date'][:19]:<20} {run['method']:<12} "
                f"{run['status']:<11} {shown}  {run['run_dir']}{mark}"
            )
        if not all(is_current_code(run) for run in self.runs):
            lines.append(
                "* made by other code than this installation's: its files and figures stay "
                "as they were ('gripopt report' rebuilds them from its own records), but a "
                "new run simulates its designs again"
            )
        return "\n".join(lines)

    def tables(self) -> dict[str, list[dict]]:
        """``runs``: run_id, task, date (UTC ISO), method, status, best_objective (f, None
        until finished), n_points, run_dir, is_current_code (made by this code)."""
        return {
            "runs": [
                {
                    **{name: run.get(name) for name in RUN_COLUMNS[:-1]},
                    "is_current_code": is_current_code(run),
                }
                for run in self.runs
            ]
        }


def runs(out="results") -> RunsResult:
    """The runs in the store of an output root.

    Parameters
    ----------
    out : path
        The output root holding ``gripopt.sqlite`` (``gripopt optimize``'s ``--out``).

    Returns
    -------
    RunsResult
        The runs, oldest first; ``tables()["runs"]`` as rows.

    Examples
    --------
    >>> import gripopt
    >>> listed = gripopt.runs("results")
    >>> [run["best_objective"] for run in listed.tables()["runs"]]  # f, in [0, 1]
    """
    from gripopt.search.store import FILE_NAME, Store

    path = Path(out) / FILE_NAME
    if not path.is_file():
        raise JobError(f"no store at {path}: run 'gripopt optimize' first or pass --out")
    with Store(path) as store:
        found = store.runs()
    return RunsResult(path, tuple(found))


@dataclass(frozen=True, repr=False)
class ReportResult(JobResult):
    """A run's files rebuilt from the store."""

    run_dir: Path  #: the run directory
    run: dict  #: the run as the store holds it (run_id, task, method, status, best, ...)
    task: Any  #: the run's task (its ``task.resolved.yaml``)
    store: Path  #: the store file
    units: str  #: unit of the finger STLs
    files: tuple[Path, ...] = ()  #: the files written

    @property
    def run_id(self) -> str:
        """The run's id."""
        return self.run["run_id"]

    def summary(self) -> str:
        return f"rebuilt {self.run_dir}/report.html"

    def write(self, out) -> list[Path]:
        """Write the run directory's files rebuilt from the store into ``out`` instead;
        returns their paths."""
        from gripopt.jobs._run_files import rebuild_outputs

        out = check_writable(Path(out))
        return rebuild_outputs(self.store, self.run_id, self.task, out, units=self.units)


def rebuild_report(run_dir, *, units: str = "mm") -> ReportResult:
    """Rebuild a run's report, plots and files from the store (nothing is simulated; the
    best design's reference trial is rendered again).

    Parameters
    ----------
    run_dir : path
        The run directory (``<out>/<task>/<run-id>/``, with ``task.resolved.yaml``); the
        store is ``<out>/gripopt.sqlite``.
    units : {"mm", "m"}
        Unit of the finger STLs (mm is what slicers read); the URDF stays in SI.

    Returns
    -------
    ReportResult
        The run and the files written.

    Examples
    --------
    >>> import gripopt
    >>> rebuilt = gripopt.rebuild_report("results/magnet/20261213T040000Z-1a2b3c4d", units="mm")
    >>> rebuilt.files[-1]  # .../report.html
    """
    from gripopt.jobs._base import check_units
    from gripopt.jobs._run_files import RESOLVED_TASK, rebuild_outputs
    from gripopt.search.store import FILE_NAME, Store
    from gripopt.task import load_task

    check_units(units)
    run_dir = Path(run_dir).resolve()
    store_path = run_dir.parent.parent / FILE_NAME
    if not store_path.is_file() or not (run_dir / RESOLVED_TASK).is_file():
        raise JobError(
            f"{run_dir} is not a run directory (expected {RESOLVED_TASK} in it and {store_path})"
        )
    with Store(store_path) as store:
        run = next((r for r in store.runs() if Path(r["run_dir"]) == run_dir), None)
    if run is None:
        raise JobError(f"the store {store_path} has no run with directory {run_dir}")
    task = load_task(run_dir / RESOLVED_TASK)
    files = rebuild_outputs(store_path, run["run_id"], task, units=units)
    return ReportResult(run_dir, run, task, store_path, units, tuple(files))
