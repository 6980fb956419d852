"""Exact convex pieces of the bundled part-shaped fingers, and what CoACD would give.

For stage 1's design (B*, t*) of each bundled part-shaped task, builds the fingers and
prints per side the number of exact pieces and the build time; with ``--coacd`` also
decomposes the same body with CoACD (uncached) and prints its time, its pieces and how
far their surface stands proud of the body (docs/decisions.md, "Exact pieces of
part-shaped fingers").

    python benchmarks/finger_pieces.py [--coacd]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import trimesh

import gripopt.part_shaped.insert as insert
from gripopt.evaluation.fingers import FingerBuilder
from gripopt.task import load_task

ROOT = Path(__file__).resolve().parents[1]
SCENES = [
    ("trapezoid sms", "tasks/trapezoid_eol.yaml", []),
    ("trapezoid nominal_cut", "tasks/trapezoid_eol.yaml", ["finger.family=nominal_cut"]),
    ("trapezoid sms_cutout", "tasks/trapezoid_eol_hybrid.yaml", []),
    ("bevel gear sms", "tasks/bevel_gear.yaml", []),
]


def _coacd(body: trimesh.Trimesh) -> tuple[float, int, float]:
    """CoACD as gripopt called it before: seconds, pieces, mm proud of the body."""
    import coacd

    coacd.set_log_level("error")
    start = time.perf_counter()
    parts = coacd.run_coacd(coacd.Mesh(body.vertices, body.faces), threshold=0.03, seed=0)
    seconds = time.perf_counter() - start
    proud = 0.0
    for vertices, _ in parts:
        hull = trimesh.convex.convex_hull(vertices)
        points, _ = trimesh.sample.sample_surface(hull, 20000, seed=1)
        proud = max(proud, -trimesh.proximity.signed_distance(body, points).min())
    return seconds, len(parts), proud * 1e3


def _recording_bodies(bodies: list) -> None:
    """Keep each simulated body mesh the finger builder decomposes (left, then right)."""
    build = insert._body_pieces

    def recorded(solid, mesh):
        bodies.append(mesh)
        return build(solid, mesh)

    insert._body_pieces = recorded


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--coacd", action="store_true", help="also time CoACD on each body")
    args = parser.parse_args()
    bodies: list[trimesh.Trimesh] = []
    _recording_bodies(bodies)
    for name, task_path, overrides in SCENES:
        task = load_task(ROOT / task_path, overrides)
        builder = FingerBuilder(task)
        selection = builder.stage.selection
        bodies.clear()
        start = time.perf_counter()
        geometry = builder.geometry(task.design.with_values({"B": selection.B, "t": selection.t}))
        seconds = time.perf_counter() - start
        for side, body in zip(("left", "right"), bodies, strict=True):
            pieces = getattr(geometry, f"{side}_pieces")
            line = f"{name:24s} {side:5s} {len(pieces):3d} exact pieces"
            if args.coacd:
                coacd_s, n_coacd, proud = _coacd(body)
                line += f" | CoACD {coacd_s:5.1f} s, {n_coacd} pieces, up to {proud:.2f} mm proud"
            print(line)
        print(f"{name:24s} fingers built in {seconds:.2f} s")


if __name__ == "__main__":
    main()
