"""The friction limit scanned on both engines: where a box gripped near its closed-form
slip force is held and where it is dropped.

The box and its lift are the friction-limit test's (tests/sim/test_trial.py: a 2 cm cube
of 50 g, friction 0.5, flat fingers, the protocol's lift ramp). F* is the closed-form
grip force at which the box slides exactly the drop distance during the carry
(``slip_force``, from :func:`gripopt.sim.protocol.friction_slip`). Coulomb's law says a
box gripped with k·F* is dropped for k < 1 and held for k > 1; the check asks every
engine, at its production settings, for

- dropped at every factor below 0.98,
- held at every factor above 1.02,
- one crossing from dropped to held over the whole scan.

    python benchmarks/friction_scan.py            # 0.95-1.10 F* in steps of 0.01
    python benchmarks/friction_scan.py --low 0.9 --high 1.2 --step 0.05

pybullet's alternatives to its production contacts (docs/decisions.md, "Polyhedral
contacts") scan the same box on pybullet alone:

    python benchmarks/friction_scan.py --without polyhedra   # one GJK point per step
    python benchmarks/friction_scan.py --without anchors
    python benchmarks/friction_scan.py --pybullet enableConeFriction=0 --pybullet frictionERP=0.05
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from contextlib import ExitStack
from pathlib import Path
from unittest import mock

import numpy as np

# The box is the repository's test's (tests/sim/test_trial.py): import it by name.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gripopt.sim import ENGINES, bodies, run_trial, world
from gripopt.sim._quiet_import import pybullet
from tests.sim.test_trial import box_spec, slip_force

#: Below this factor of F* the box must be dropped, above the next one held.
DROPPED_BELOW, HELD_ABOVE = 0.98, 1.02


def factors(low: float, high: float, step: float) -> list[float]:
    """The scanned factors of F*, rounded to the step's digits (1.03, not 1.0299999)."""
    n = int(round((high - low) / step)) + 1
    return [round(low + i * step, 6) for i in range(n)]


def pybullet_variant(without: Sequence[str], parameters: Sequence[str]) -> ExitStack:
    """Patches that give pybullet's trials a variant of its production contacts:
    ``without`` names what goes ("polyhedra": GJK's one point per step; "anchors"), and
    ``parameters`` (``KEY=VALUE``) override engine parameters of ``world.configure_engine``."""
    stack = ExitStack()
    if "polyhedra" in without:
        stack.enter_context(mock.patch.object(bodies, "POLYHEDRAL_CONTACTS", 0))
    if "anchors" in without:

        def set_friction(client, body, links, mu):
            for link in links:
                pybullet.changeDynamics(
                    body, link, lateralFriction=mu, frictionAnchor=0, physicsClientId=client
                )

        stack.enter_context(mock.patch.object(world, "set_friction", set_friction))
    engine_parameters = dict(world.ENGINE_PARAMETERS)
    for item in parameters:
        key, _, value = item.partition("=")
        if key not in engine_parameters:
            raise SystemExit(
                f"--pybullet {item}: no such engine parameter; one of "
                + ", ".join(sorted(engine_parameters))
            )
        kind = type(engine_parameters[key])
        engine_parameters[key] = kind(float(value)) if kind is int else kind(value)
    stack.enter_context(mock.patch.object(world, "ENGINE_PARAMETERS", engine_parameters))
    return stack


def scan(engine: str, scanned: Sequence[float]) -> list[bool]:
    """Whether the box is held at each factor of F* on ``engine``."""
    limit = slip_force(box_spec(1.0))
    return [run_trial(box_spec(k * limit), engine).status == "held" for k in scanned]


def verdict(scanned: Sequence[float], held: Sequence[bool]) -> dict:
    """The check's three answers for one engine's scan."""
    scanned, held = np.asarray(scanned), np.asarray(held, dtype=bool)
    crossings = int(np.count_nonzero(held[1:] != held[:-1]))
    return {
        "dropped below": bool(not held[scanned < DROPPED_BELOW].any()),
        "held above": bool(held[scanned > HELD_ABOVE].all()),
        "crossings": crossings,
        "passes": bool(
            not held[scanned < DROPPED_BELOW].any()
            and held[scanned > HELD_ABOVE].all()
            and crossings == 1
        ),
    }


def markdown_table(scanned: Sequence[float], rows: dict[str, list[bool]]) -> str:
    """One row per engine: H (held) or - (dropped) per factor, then the verdict."""
    head = "| engine | " + " | ".join(f"{k:.2f}" for k in scanned) + " | verdict |"
    lines = [head, "|---|" + "---|" * len(scanned) + "---|"]
    for engine, held in rows.items():
        answer = verdict(scanned, held)
        text = (
            f"{'passes' if answer['passes'] else 'fails'}: dropped below {DROPPED_BELOW} "
            f"{'yes' if answer['dropped below'] else 'no'}, held above {HELD_ABOVE} "
            f"{'yes' if answer['held above'] else 'no'}, {answer['crossings']} crossing(s)"
        )
        lines.append(
            f"| {engine} | " + " | ".join("H" if h else "-" for h in held) + f" | {text} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--low", type=float, default=0.95, help="lowest factor of F*")
    parser.add_argument("--high", type=float, default=1.10, help="highest factor of F*")
    parser.add_argument("--step", type=float, default=0.01, help="step of the factor")
    parser.add_argument("--engine", choices=ENGINES, action="append", help="default: both")
    parser.add_argument(
        "--without",
        choices=("polyhedra", "anchors"),
        action="append",
        default=[],
        help="pybullet alone, without its polyhedral contacts or friction anchors",
    )
    parser.add_argument(
        "--pybullet",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="pybullet alone, with this engine parameter, e.g. frictionERP=0.05",
    )
    args = parser.parse_args(argv)
    scanned = factors(args.low, args.high, args.step)
    engines = args.engine or ENGINES
    if args.without or args.pybullet:
        engines = ["pybullet"]
    with pybullet_variant(args.without, args.pybullet):
        rows = {engine: scan(engine, scanned) for engine in engines}
    sys.stdout.write(markdown_table(scanned, rows) + "\n")


if __name__ == "__main__":
    main()
