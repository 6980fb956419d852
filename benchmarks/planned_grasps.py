"""Are the planner's grasps held? Parts nobody here made, planned and simulated.

For each part the planner (``gripopt plan``'s ``plan_for_task``, with its friction test at
μ 0.5) ranks its top grasps for flat fingers; each grasp is then simulated at its
reference pose (no pose error) with flat fingers, as ``grasp: auto`` would use it. The
table says whether the top grasp is held and how far down the list the first grasp that
is not held comes.

The parts: the block (``block.urdf``, a 100 × 18 × 18 mm box), the lego brick
(``lego/lego.urdf``) and the mug (``objects/mug.urdf``) of ``pybullet_data``, which
ships with pybullet, read through their URDFs; and an ISO 4032 M8 hex nut (13 mm
across flats, 6.8 mm thick, an 8 mm bore), which ``pybullet_data`` lacks and this
script makes with trimesh.

    python benchmarks/planned_grasps.py > /tmp/planned_grasps.md
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import trimesh
import yaml

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.planning.grasps import plan_for_task
from gripopt.task import load_task

#: Grasps simulated per part (the planner's top ones).
TOP_K = 10
#: name → (where the mesh comes from, mass): a pybullet_data URDF, or "hex_nut".
PARTS = {
    "hex_nut": ("hex_nut", "5 g"),
    "block": ("block.urdf", "20 g"),
    "lego": ("lego/lego.urdf", "10 g"),
    "mug": ("objects/mug.urdf", "100 g"),
}


def hex_nut(path: Path) -> Path:
    """An ISO 4032 M8 nut as an STL in mm: a hexagonal prism 13 mm across flats and
    6.8 mm thick, less an 8 mm bore (threads left out)."""
    across_corners = 13.0 / math.cos(math.radians(30))
    prism = trimesh.creation.cylinder(radius=across_corners / 2, height=6.8, sections=6)
    bore = trimesh.creation.cylinder(radius=4.0, height=8.0, sections=48)
    nut = prism.difference(bore, engine="manifold")
    nut.export(path)
    return path


def part_file(name: str, directory: Path) -> tuple[Path, str]:
    """The part's mesh or URDF file and its units."""
    source, _ = PARTS[name]
    if source == "hex_nut":
        return hex_nut(directory / "hex_nut.stl"), "mm"
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / source, "m"


def task_document(mesh: Path, units: str, mass: str, stroke_mm: float) -> dict:
    """A flat-finger task of the part at the TCP, grasp planned (``grasp: auto``)."""
    return {
        "name": mesh.stem,
        "object": {"mesh": str(mesh), "units": units, "mass": mass, "friction": 0.5},
        "gripper": {
            "stroke": f"{stroke_mm:g} mm",
            "max_force": "20 N",
            "closing_speed": "50 mm/s",
            "finger_length": "100 mm",
            "finger_thickness": "20 mm",
            "tcp_offset": "75 mm",
        },
        "grasp": "auto",
        "uncertainty": {
            "generator": "sobol",
            "distribution": "uniform",
            "bounds": {"x": "1 mm", "y": "1 mm", "Rz": "2 deg"},
        },
        "finger": {"family": "flat", "B": "20 mm"},
        "evaluation": {
            "n_trials": 1,
            "seed": 1,
            "lift_distance": "50 mm",
            "motion_distance": "0 mm",
            "hold_time": "0.2 s",
        },
    }


def _stroke_mm(mesh_path: Path, units: str) -> float:
    """A stroke that opens 20 mm wider than the part's largest side."""
    from gripopt.geometry.exchange import load_mesh

    if mesh_path.suffix == ".urdf":
        from gripopt.geometry.exchange import urdf_geometry

        extent = float(np.max(urdf_geometry(mesh_path)[0].extents))
    else:
        extent = float(np.max(load_mesh(mesh_path, 1e-3 if units == "mm" else 1.0).extents))
    return 10 * math.ceil((extent * 1e3 + 20) / 10)


def measure_part(name: str, directory: Path, executor: Executor, top_k: int = TOP_K) -> dict:
    """Plan the part's top grasps and simulate each at its reference pose."""
    mesh, units = part_file(name, directory)
    document = task_document(mesh, units, PARTS[name][1], _stroke_mm(mesh, units))
    path = directory / f"{name}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    planning_task = load_task(path)
    grasps = plan_for_task(planning_task, top_k=top_k)
    statuses = []
    start = time.perf_counter()
    for grasp in grasps:
        given = {**document, "grasp": grasp.to_fragment()}
        path.write_text(yaml.safe_dump(given, sort_keys=False))
        task = load_task(path)
        (result,) = Evaluator(task, executor, n_trials=1).reference_results(task.design)
        statuses.append(result.status)
    first_failing = next(
        (rank for rank, status in enumerate(statuses, start=1) if status != "held"), None
    )
    return {
        "part": name,
        "faces": len(planning_task.part.faces),
        "stroke_mm": document["gripper"]["stroke"],
        "planned": len(grasps),
        "outside_cone": grasps.n_outside_cone,
        "statuses": statuses,
        "top_held": bool(statuses) and statuses[0] == "held",
        "first_failing_rank": first_failing,
        "top_margin_deg": (math.degrees(grasps[0].friction_margin) if grasps else None),
        "simulation_s": time.perf_counter() - start,
    }


def measure(
    names: Sequence[str] = tuple(PARTS),
    top_k: int = TOP_K,
    n_jobs: int = 1,
    log: Callable[[str], None] | None = None,
) -> list[dict]:
    """One row per part (:func:`measure_part`)."""
    log = log or (lambda line: None)
    rows = []
    with (
        tempfile.TemporaryDirectory(prefix="planned-grasps-") as scratch,
        Executor(n_jobs=n_jobs) as executor,
    ):
        for name in names:
            rows.append(measure_part(name, Path(scratch), executor, top_k))
            log(f"{name}: {rows[-1]['statuses']}")
    return rows


def markdown_table(rows: Sequence[dict]) -> str:
    lines = [
        "| part | faces | stroke | grasps planned | rejected by the friction test "
        "| top grasp | its friction margin | first grasp not held |",
        "|---|---:|---:|---:|---:|---|---:|---|",
    ]
    for row in rows:
        failing = row["first_failing_rank"]
        first = (
            f"rank {failing} ({row['statuses'][failing - 1]})"
            if failing
            else f"none of {row['planned']}"
        )
        margin = row["top_margin_deg"]
        lines.append(
            f"| {row['part']} | {row['faces']} | {row['stroke_mm']} | {row['planned']} | "
            f"{row['outside_cone']} | {'held' if row['top_held'] else 'not held'} | "
            f"{'' if margin is None else f'{margin:.1f}°'} | {first} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--parts", nargs="+", default=list(PARTS), choices=list(PARTS))
    parser.add_argument("--top", type=int, default=TOP_K, help="grasps simulated per part")
    arguments = parser.parse_args(argv)
    rows = measure(arguments.parts, arguments.top, log=lambda line: sys.stderr.write(line + "\n"))
    sys.stdout.write(markdown_table(rows))


if __name__ == "__main__":
    main()
