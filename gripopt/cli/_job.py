"""How a command runs its job: the one rule that takes the job's arguments from the
parsed command line, and :class:`Job`, the ``run`` of a command that calls its job and
prints the result's summary.

A command declares ``parser.set_defaults(run=Job("gripopt.jobs.export:export",
("task", "design")))``: the job is named, not imported, so that it is imported only when
the command runs (``gripopt --help`` starts fast without the simulation's libraries).
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from gripopt.cli._common import TerminalProgress, worker_options

#: Job keywords whose option has a dest of another name in every command: ``args.run``
#: is the command itself, so ``--run`` is kept as ``from_run``.
SHARED_DESTS = {"run": "from_run"}

#: What :func:`gripopt.cli.main` keeps in the parsed arguments besides the options.
NOT_OPTIONS = frozenset({"command", "debug", "run", "argv", "after_work"})


def job_keywords(job, args, skip: int = 0, dests: Mapping[str, str] | None = None) -> dict:
    """The keywords of ``job`` (after its first ``skip`` parameters, given by position)
    that the command line gives: each is the argparse dest of its name (or of
    ``dests[name]`` where the option's name differs); ``workers`` is made from
    ``--jobs``, ``--backend`` and ``--scheduler`` (:func:`~._common.add_worker_arguments`)."""
    dests = {**SHARED_DESTS, **(dests or {})}
    keywords = {}
    for name in list(inspect.signature(job).parameters)[skip:]:
        dest = dests.get(name, name)
        if name == "workers" and hasattr(args, "jobs"):
            keywords[name] = worker_options(args)
        elif dest not in NOT_OPTIONS and hasattr(args, dest):
            keywords[name] = getattr(args, dest)
    return keywords


def call_job(job, args, *positional, dests: Mapping[str, str] | None = None, **given):
    """``job(*positional, ...)`` with its keywords from the command line
    (:func:`job_keywords`) and those ``given`` by the command; a job that reports its
    progress and is given none shows it on the terminal (:class:`~._common.TerminalProgress`)."""
    keywords = {**job_keywords(job, args, len(positional), dests), **given}
    if "progress" in inspect.signature(job).parameters and "progress" not in keywords:
        with TerminalProgress() as progress:
            return job(*positional, **keywords, progress=progress)
    return job(*positional, **keywords)


@dataclass(frozen=True)
class Job:
    """The ``run`` of a command: import the job ``"module:function"``, call it with the
    dests ``positional`` by position and the rest by :func:`job_keywords` (``dests``: job
    keyword → dest where the names differ), print its summary and return 0 — or what
    ``finish(args, result)`` returns (a command's own exit code or messages).

    ``call`` is how the job is called (:func:`call_job`, or a wrapper of it such as the
    store-backed commands' :func:`~._store.call_store_backed`)."""

    target: str
    positional: tuple[str, ...] = ("task",)
    dests: Mapping[str, str] = field(default_factory=dict)
    finish: Callable[..., int] | None = None
    call: Callable[..., object] = call_job

    def load(self):
        module, _, name = self.target.partition(":")
        return getattr(importlib.import_module(module), name)

    def __call__(self, args) -> int:
        job = self.load()
        # The positional dests are the job's first parameters, in order: a job whose
        # signature moved them would otherwise take one argument for another.
        first = list(inspect.signature(job).parameters)[: len(self.positional)]
        if [self.dests.get(name, name) for name in first] != list(self.positional):
            raise TypeError(
                f"{self.target} takes {first} first, not the command's {self.positional}"
            )
        positional = [getattr(args, dest) for dest in self.positional]
        result = self.call(job, args, *positional, dests=self.dests)
        print(result.summary())
        return 0 if self.finish is None else self.finish(args, result)
