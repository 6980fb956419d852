"""The ``bench`` job: runs the performance benchmark of gripopt's source checkout.

The benchmark is a developer tool kept outside the package, in ``benchmarks/bench.py``
(as scikit-learn keeps its ``benchmarks/``; docs/decisions.md). This job finds it beside
the package (an editable install from the checkout), checks the settings, runs it and
hands back the figures; installed without the checkout, it says how to get one.
"""

from __future__ import annotations

import functools
import importlib.util
import json as json_module
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from gripopt.jobs._base import JobError, JobResult, Progress, checked_output_file, write_or_rescue
from gripopt.task import (
    Evaluation,
    choice,
    declared_field,
    integer,
    load_task,
    option_value,
    read_input_text,
)

#: The checkout's measurement scripts: beside the package's folder.
BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@functools.cache
def bench_script() -> ModuleType:
    """``benchmarks/bench.py`` of the source checkout as a module, loaded once (a
    :class:`JobError` when gripopt is installed without its checkout)."""
    path = BENCHMARKS / "bench.py"
    # a checkout has its pyproject.toml there; site-packages may hold another "benchmarks"
    if not (path.is_file() and (BENCHMARKS.parent / "pyproject.toml").is_file()):
        raise JobError(
            f"gripopt bench runs the benchmark of gripopt's source checkout, and this "
            f"installation ({Path(__file__).resolve().parents[1]}) has none beside it "
            f"(no {path}): clone the gripopt repository, install it from there with "
            "'pip install -e .' and run gripopt bench in that environment"
        )
    spec = importlib.util.spec_from_file_location("gripopt_bench_script", path)
    module = importlib.util.module_from_spec(spec)
    # dataclasses look the module up in sys.modules while it is executed; the script
    # imports its shared modules (_scenes, _bench_*) by name, as when run from its folder.
    sys.modules[spec.name] = module
    sys.path.insert(0, str(BENCHMARKS))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(BENCHMARKS))
    return module


@dataclass(frozen=True, repr=False)
class BenchResult(JobResult):
    """The figures of one benchmark run (docs/performance.md) and the files written."""

    figures: dict  # the JSON-serialisable result of run_bench
    files: tuple[Path, ...] = ()

    @property
    def measurements(self) -> list[dict]:
        """The table's rows: name, label, value (SI), unit, display, target, ok."""
        return self.figures["measurements"]

    @property
    def passed(self) -> dict[str, bool]:
        """A flag per target measured: True when every row held to it meets it."""
        return self.figures["pass"]

    @property
    def all_pass(self) -> bool:
        """Every target measured is met."""
        return self.figures["all_pass"]

    def json_text(self) -> str:
        """The figures as JSON (``--json``)."""
        return json_module.dumps(self.figures, indent=1) + "\n"

    def markdown(self) -> str:
        """The measurements as a markdown table (``--markdown``), for docs/performance.md."""
        return bench_script().format_markdown(self.figures)

    def summary(self, markdown: bool = False) -> str:
        """The measurements as a plain-text table (a markdown table with ``markdown``)."""
        return self.markdown() if markdown else bench_script().format_table(self.figures)

    def write(self, out) -> list[Path]:
        """Write the figures as JSON to ``out`` (a ``.md`` path: the markdown table; a
        failed write keeps the text in a temporary file the error names)."""
        path = checked_output_file(out, "--json")
        text = self.markdown() if path.suffix.lower() == ".md" else self.json_text()
        write_or_rescue(path, text, "--json")
        return [path]

    def tables(self) -> dict[str, list[dict]]:
        """``measurements``: the table's rows; ``stages``: each stage's wall and CPU s."""
        return {"measurements": list(self.measurements), "stages": list(self.figures["stages"])}


class _StageProgress:
    """run_bench's ``progress(label)`` at the start of each stage as the jobs'
    ``progress(label, 0, 1)`` at its start and ``progress(label, 1, 1)`` at its end."""

    def __init__(self, progress: Progress):
        self.progress, self.current = progress, None

    def __call__(self, label: str) -> None:
        self.finish()
        self.current = label
        self.progress(label, 0, 1)

    def finish(self) -> None:
        if self.current is not None:
            self.progress(self.current, 1, 1)
            self.current = None


def bench(
    task="tasks/magnet.yaml",
    *,
    trials: int = 40,
    part_trials: int = 8,
    with_optimization: bool = True,
    json=None,
    repeats: int = 3,
    optimization_overrides: Sequence[str] = (),
    part_shaped_overrides: Sequence[str] = (),
    part_shaped_tasks: dict[str, str] | None = None,
    search_grids: dict[str, tuple] | None = None,
    stages: Sequence[str] | None = None,
    protocol: Sequence[str] = (),
    progress: Progress | None = None,
) -> BenchResult:
    """Measure the figures of docs/performance.md side by side in one run, with
    ``benchmarks/bench.py`` of the source checkout (its docstring lists the stages).
    Takes minutes; timings are of this machine, now.

    Parameters
    ----------
    task : path
        A relative path not found from here is the repository's (default the magnet).
    trials, part_trials, with_optimization, json, stages
        The command's ``--trials`` (1 to 100000), ``--part-trials``, not
        ``--no-optimization``, ``--json`` (a ``.md`` path: the markdown table; checked
        before the work) and ``--stage`` (default all stages).
    protocol : sequence of str
        The command's ``--protocol``: a candidate trial protocol as task overrides
        (``evaluation.rest_time=20 ms``), checked on the task before the work; the
        protocol stage compares it with today's protocol end to end.
    repeats, optimization_overrides, part_shaped_overrides, part_shaped_tasks, search_grids
        Settings of the script's ``run_bench`` (the best of ``repeats`` is reported;
        ``dotted.key=value`` overrides; the scenes and grids), which the tests shrink.
    progress : callable, optional
        ``progress(stage, 0, 1)`` as each stage starts, ``progress(stage, 1, 1)`` as it
        ends (``stage`` its label).

    Returns
    -------
    BenchResult
        ``figures`` (s, trials/s, MB), ``measurements``, ``all_pass``; ``summary()`` the
        table, ``write(out)`` the JSON.

    Examples
    --------
    >>> import gripopt
    >>> gripopt.bench(trials=20, with_optimization=False, json="bench.json").passed
    """
    option_value("--trials", trials, declared_field(Evaluation, "n_trials"))
    script = bench_script()
    names = [stage.name for stage in script.STAGES]
    for name in stages or ():
        option_value("--stage", name, choice(names[0], names))
    option_value("--part-trials", part_trials, integer(8, 1))
    json_path = checked_output_file(json, "--json")
    task_path = script.resolve_task_path(task)
    read_input_text(task_path, "task file")  # a missing task fails now
    if protocol:
        load_task(task_path, list(protocol))  # a bad override fails now, naming the field
    progress_lines = _StageProgress(progress or (lambda what, done, total: None))
    figures = script.run_bench(
        task,
        n_trials=trials,
        repeats=repeats,
        with_optimization=with_optimization,
        optimization_overrides=optimization_overrides,
        progress=progress_lines,
        n_part_trials=part_trials,
        part_shaped_overrides=part_shaped_overrides,
        part_shaped_tasks=part_shaped_tasks,
        search_grids=search_grids,
        stages=stages,
        protocol_overrides=tuple(protocol),
    )
    progress_lines.finish()
    result = BenchResult(figures)
    if json_path is None:
        return result
    return BenchResult(figures, tuple(result.write(json_path)))
