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
import time
from dataclasses import replace

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.evidence.crosscheck import slice_designs
from gripopt.sim import trial, world
from gripopt.sim._quiet_import import pybullet
from gripopt.task import load_task

N_WORKERS = 2
N_SERVERS = 50


def _on_fresh_server(specs):
    """``trial.run_trials`` as it was: the chunk on a server of its own."""
    results = []
    with world.connect() as client:
        for spec in specs:
            start = time.perf_counter()
            result = trial.simulate(spec, spec.timestep, client=client)
            if result.status == "invalid":
                result = trial.simulate(spec, 0.5 * spec.timestep, client=client)
            results.append(replace(result, wall_time=time.perf_counter() - start))
    return results


def _server_costs() -> tuple[float, float]:
    """s to open and close a server; s to reset one."""
    start = time.perf_counter()
    for _ in range(N_SERVERS):
        with world.connect():
            pass
    opened = (time.perf_counter() - start) / N_SERVERS
    client = world.kept_client()
    start = time.perf_counter()
    for _ in range(N_SERVERS):
        pybullet.resetSimulation(physicsClientId=client)
    return opened, (time.perf_counter() - start) / N_SERVERS


def _outcomes(results) -> bytes:
    """The results without their wall times, as bytes: equal bytes, the same trials."""
    return pickle.dumps([replace(result, wall_time=0.0) for result in results])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task")
    parser.add_argument("--repeats", type=int, default=3)
    arguments = parser.parse_args()
    task = load_task(arguments.task)
    opened, reset = _server_costs()
    print(f"a server opened and closed: {1e3 * opened:.1f} ms; reset: {1e3 * reset:.2f} ms "
          f"(mean of {N_SERVERS})")
    with Executor(n_jobs=N_WORKERS) as executor:
        evaluator = Evaluator(task, executor)
        start_design = evaluator.fingers.stage1_design(task.design) or task.design
        first = task.free[0]
        _, designs = slice_designs(task, start_design, first.name)
        designs = [d for d in designs if evaluator.fingers.infeasibility(d) is None]
        evaluator.fingers.build_all(designs, executor)
        specs = [spec for design in designs for spec in evaluator.specs(design)]
        n_chunks = len(executor.chunk_sizes(len(specs)))
        print(f"{task.name}: the {first.name} slice, {len(designs)} designs, {len(specs)} "
              f"trials in {n_chunks} chunks on {N_WORKERS} workers")
        executor.map(trial.run_trials, specs[:N_WORKERS])  # start the workers
        reference = None
        for repeat in range(arguments.repeats):
            line = []
            for name, function in (("a server per chunk", _on_fresh_server),
                                   ("kept servers", trial.run_trials)):
                start = time.perf_counter()
                results = _outcomes(executor.map(function, specs))
                line.append(f"{name} {time.perf_counter() - start:.2f} s")
                if reference is None:
                    reference = results
                if results != reference:
                    raise SystemExit("the two ways gave different trials")
            print(f"  repeat {repeat + 1}: " + ", ".join(line))


if __name__ == "__main__":
    main()
