"""What a worker's kept pybullet server saves: a new server per chunk against one per thread.

Prints the cost of opening and closing a headless pybullet server and of resetting one,
then simulates the first slice of the task's coordinate search (its designs' trials, as
one map through two workers, cut as ``Executor.chunk_sizes`` cuts it) twice per repeat,
alternating: each chunk on a server of its own (the pool before 2026-12-24) and every
chunk on its worker's kept server (``world.kept_client``). The results are the same bit
for bit; the script checks it.

    python benchmarks/kept_server.py tasks/magnet.yaml
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from dataclasses import replace

import cloudpickle  # joblib's: it sends the workers their tasks
import pybullet
from _repository import task_file

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.evidence.crosscheck import slice_designs
from gripopt.sim import trial, world
from gripopt.sim.protocol import with_half_step_retry
from gripopt.task import load_task

N_WORKERS = 2
N_SERVERS = 50


def on_fresh_server(specs):
    """``trial.run_trials`` as it was: the chunk on a server of its own."""
    results = []
    with world.connect() as client:
        for spec in specs:
            results.append(
                with_half_step_retry(
                    lambda timestep, spec=spec: trial.simulate(spec, timestep, client=client),
                    spec.timestep,
                )
            )
    return results


def server_costs(n: int = N_SERVERS) -> tuple[float, float]:
    """s to open and close a server; s to reset one (means of ``n``)."""
    start = time.perf_counter()
    for _ in range(n):
        with world.connect():
            pass
    opened = (time.perf_counter() - start) / n
    client = world.kept_client()
    start = time.perf_counter()
    for _ in range(n):
        pybullet.resetSimulation(physicsClientId=client)
    return opened, (time.perf_counter() - start) / n


def outcomes(results) -> bytes:
    """The results without their wall times, as bytes: equal bytes, the same trials."""
    return pickle.dumps([replace(result, wall_time=0.0) for result in results])


def slice_specs(task, n_trials: int | None = None) -> tuple[str, int, list]:
    """The first free variable, the number of feasible designs of its slice through the
    start design and their trials' specs (``n_trials`` perturbed trials a variant)."""
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor, n_trials=n_trials)
        start_design = evaluator.fingers.stage1_design(task.design) or task.design
        first = task.free[0]
        _, designs = slice_designs(task, start_design, first.name)
        designs = [d for d in designs if evaluator.fingers.infeasibility(d) is None]
        return first.name, len(designs), [s for d in designs for s in evaluator.specs(d)]


def measure(specs, repeats: int = 3) -> dict:
    """The specs mapped through :data:`N_WORKERS` workers both ways, alternating: the
    seconds of each map per repeat, and the number of chunks. Raises when the two ways
    give other trials."""
    # The workers run this module's chunk function: sent by value (it is no package's).
    cloudpickle.register_pickle_by_value(sys.modules[on_fresh_server.__module__])
    ways = {"a server per chunk": on_fresh_server, "kept servers": trial.run_trials}
    seconds = {name: [] for name in ways}
    with Executor(n_jobs=N_WORKERS) as executor:
        n_chunks = len(executor.chunk_sizes(len(specs)))
        executor.map(trial.run_trials, specs[:N_WORKERS])  # start the workers
        reference = None
        for _ in range(repeats):
            for name, function in ways.items():
                start = time.perf_counter()
                results = outcomes(executor.map(function, specs))
                seconds[name].append(time.perf_counter() - start)
                reference = results if reference is None else reference
                if results != reference:
                    raise RuntimeError("the two ways gave different trials")
    return {"n_chunks": n_chunks, "seconds": seconds}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", type=task_file)
    parser.add_argument("--repeats", type=int, default=3)
    arguments = parser.parse_args(argv)
    task = load_task(arguments.task)
    opened, reset = server_costs()
    sys.stdout.write(
        f"a server opened and closed: {1e3 * opened:.1f} ms; reset: "
        f"{1e3 * reset:.2f} ms (mean of {N_SERVERS})\n"
    )
    variable, n_designs, specs = slice_specs(task)
    m = measure(specs, arguments.repeats)
    sys.stdout.write(
        f"{task.name}: the {variable} slice, {n_designs} designs, {len(specs)} "
        f"trials in {m['n_chunks']} chunks on {N_WORKERS} workers\n"
    )
    for repeat in range(arguments.repeats):
        sys.stdout.write(
            f"  repeat {repeat + 1}: "
            + ", ".join(f"{name} {times[repeat]:.2f} s" for name, times in m["seconds"].items())
            + "\n"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
