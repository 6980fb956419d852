"""Exact convex pieces of part-shaped fingers, and what CoACD would give.

For stage 1's design (B*, t*) of each bundled part-shaped task, and of any task given
with ``--task`` (a part from elsewhere), builds the fingers and prints per side the
number of exact pieces and the pybullet links they take (a finger has
``gripopt.sim.bodies.MAX_FINGER_LINKS``; more pieces share links as compounds), and the
pair's build time; ``--B`` builds at another width (t stays t*). With ``--coacd`` it also
decomposes the same body with CoACD (uncached) and prints its time, its pieces and how
far their surface stands proud of the body (docs/decisions.md, "Exact pieces of
part-shaped fingers"). The body is the union of its exact pieces: they are the body
exactly (their volumes add up to its own), so CoACD gets the solid the builder cut.

    python benchmarks/finger_pieces.py [--coacd] [--task TASK.yaml ...] [--B MM]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import trimesh

from gripopt.evaluation.fingers import FingerBuilder
from gripopt.sim.bodies import MAX_FINGER_LINKS
from gripopt.task import load_task

ROOT = Path(__file__).resolve().parents[1]
SCENES = [
    ("trapezoid sms", ROOT / "tasks/trapezoid_eol.yaml", []),
    ("trapezoid nominal_cut", ROOT / "tasks/trapezoid_eol.yaml", ["finger.family=nominal_cut"]),
    ("trapezoid sms_cutout", ROOT / "tasks/trapezoid_eol_hybrid.yaml", []),
    ("bevel gear sms", ROOT / "tasks/bevel_gear.yaml", []),
]
SIDES = ("left", "right")


def body_of(pieces) -> trimesh.Trimesh:
    """The solid whose convex pieces these are: the union of their hulls."""
    hulls = [trimesh.convex.convex_hull(vertices) for vertices in pieces]
    return hulls[0] if len(hulls) == 1 else trimesh.boolean.union(hulls, engine="manifold")


def coacd_pieces(body: trimesh.Trimesh) -> tuple[float, int, float]:
    """CoACD as gripopt called it before: seconds, pieces, m proud of the body."""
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
    return seconds, len(parts), float(proud)


def measure(scenes=SCENES, with_coacd: bool = False, width: float | None = None) -> list[dict]:
    """Per scene: the fingers' build time (s), their collision model and per side the
    exact pieces (and, ``with_coacd``, CoACD's seconds, pieces and m proud); at stage 1's
    (B*, t*), or at B = ``width`` (m) and t*."""
    rows = []
    for name, task_path, overrides in scenes:
        task = load_task(task_path, overrides)
        builder = FingerBuilder(task)
        selection = builder.stage.selection  # stage 1 is not timed
        start = time.perf_counter()
        B = selection.B if width is None else width
        geometry = builder.geometry(task.design.with_values({"B": B, "t": selection.t}))
        seconds = time.perf_counter() - start
        sides = {}
        for side in SIDES:
            pieces = getattr(geometry, f"{side}_pieces")
            sides[side] = {
                "pieces": pieces,
                "coacd": coacd_pieces(body_of(pieces)) if with_coacd else None,
            }
        rows.append(
            {
                "scene": name,
                "seconds": seconds,
                "sides": sides,
                "B": B,
                "t": selection.t,
                "collision_model": geometry.collision_model,
            }
        )
    return rows


def format_rows(rows: list[dict]) -> str:
    lines = []
    for row in rows:
        for side, found in row["sides"].items():
            n = len(found["pieces"])
            line = (
                f"{row['scene']:24s} {side:5s} {n:4d} exact pieces in "
                f"{min(n, MAX_FINGER_LINKS):2d} links"
            )
            if found["coacd"] is not None:
                coacd_s, n_coacd, proud = found["coacd"]
                line += (
                    f" | CoACD {coacd_s:5.1f} s, {n_coacd} pieces, up to {proud * 1e3:.2f} mm proud"
                )
            lines.append(line)
        lines.append(
            f"{row['scene']:24s} B {row['B'] * 1e3:.2f} mm, t {row['t'] * 1e3:.2f} mm: "
            f"fingers built in {row['seconds']:.2f} s"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--coacd", action="store_true", help="also time CoACD on each body")
    parser.add_argument(
        "--task",
        action="append",
        default=[],
        type=Path,
        help="also a part-shaped task of your own (repeatable)",
    )
    parser.add_argument(
        "--bundled",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="the bundled tasks too (default: yes)",
    )
    parser.add_argument(
        "--B", type=float, metavar="MM", help="build at this width (mm) instead of stage 1's B*"
    )
    args = parser.parse_args(argv)
    scenes = (SCENES if args.bundled else []) + [(path.stem, path, []) for path in args.task]
    width = None if args.B is None else args.B * 1e-3
    sys.stdout.write(format_rows(measure(scenes, with_coacd=args.coacd, width=width)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
