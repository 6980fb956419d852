"""How a static-hold test's case spreads over nudged starts, for several approach gaps.

A grasp is chaotic: moving a start by 0.1 µm moves the final pose by ~0.1 mm. A case of
`tests/sim/test_static_hold.py` (a clamped part must not move relative to the fingers
between the two measurements) runs from one start, so it is one draw of that spread.
This script runs one case from its start and from N starts nudged by 0.1-0.6 µm (along
x, y and z in turn, alternating in sign), for each approach gap given
(``evaluation.approach_gap``; ``none`` is the whole free approach), and prints how far
the part turned and moved: the largest turn and how many starts turned past the test's
limit (docs/decisions.md, "The free approach is skipped once the part rests").

    python benchmarks/static_hold_nudges.py
    python benchmarks/static_hold_nudges.py --scene disc-V --config x+1mm --gaps none,1mm
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

# The cases are the repository's tests' (tests/sim/test_static_hold.py): import them by name.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gripopt.common.units import to_si
from gripopt.sim import ENGINES, run_trial
from tests.sim.test_static_hold import NO_COUPLE, SCENES, hold_limits, relative_motion, spec_for

NUDGE = 1.0e-7  # m, the smallest nudge; start k is moved by (1 + k // 3) of it


def nudged_starts(pose: np.ndarray, n: int) -> list[np.ndarray]:
    """``pose`` and ``n`` copies moved by 0.1, 0.1, 0.1, 0.2, ... µm along x, y, z in turn,
    the sign alternating."""
    starts = [pose.copy()]
    for k in range(n):
        moved = pose.copy()
        moved[k % 3] += (1 + k // 3) * NUDGE * (-1) ** k
        starts.append(moved)
    return starts


def measure(engine: str, scene: str, config: str, gaps, n_nudges: int) -> list[dict]:
    """Per gap (m or None): the turns (deg) and moves (m) from the start and each nudge."""
    spec = spec_for(scene, *NO_COUPLE[config])
    rows = []
    for gap in gaps:
        turns, moves = [], []
        for start in nudged_starts(spec.object_pose, n_nudges):
            result = run_trial(replace(spec, approach_gap=gap, object_pose=start), engine)
            move, turn = relative_motion(result)
            turns.append(turn)
            moves.append(move)
        rows.append({"gap": gap, "turns": turns, "moves": moves})
    return rows


def format_rows(rows: list[dict], config: str) -> str:
    max_move, max_turn = hold_limits(config)
    lines = [f"limits: {max_move * 1e3:.2f} mm, {max_turn:.1f} deg"]
    for row in rows:
        gap = "whole approach" if row["gap"] is None else f"gap {row['gap'] * 1e3:g} mm"
        turns, moves = np.array(row["turns"]), np.array(row["moves"])
        past = int(((turns > max_turn) | (moves > max_move)).sum())
        lines.append(
            f"{gap}: its start {turns[0]:.3f} deg; over {len(turns)} starts the largest turn "
            f"{turns.max():.3f} deg, move {moves.max() * 1e3:.3f} mm; past the limits: "
            f"{past} of {len(turns)}"
        )
    return "\n".join(lines) + "\n"


def _gap(text: str) -> float | None:
    return None if text == "none" else to_si(text, "length")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--engine", choices=ENGINES, default="pybullet")
    parser.add_argument("--scene", choices=sorted(SCENES), default="disc-shallow-V")
    parser.add_argument("--config", choices=sorted(NO_COUPLE), default="Rx+5deg")
    parser.add_argument(
        "--gaps",
        default="none,0.5mm,1mm,2mm",
        help="approach gaps, comma-separated ('none': the whole approach; default %(default)s)",
    )
    parser.add_argument("--nudges", type=int, default=15, help="nudged starts (%(default)s)")
    args = parser.parse_args(argv)
    gaps = [_gap(text.strip()) for text in args.gaps.split(",")]
    rows = measure(args.engine, args.scene, args.config, gaps, args.nudges)
    sys.stdout.write(format_rows(rows, args.config))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
