"""Where a store's trial time went: per design and part variant, the trials, the simulated
time and the workers' wall time, and the share of the trials whose simulated time passes
``--long`` (a cruise that was never cut short: the part kept moving relative to the
fingers).

Reads any result store (a run's output directory or its ``gripopt.sqlite``), e.g. the
one ``gripopt baselines`` writes (docs/performance.md):

    gripopt baselines tasks/trapezoid_eol.yaml --out /tmp/b --store /tmp/b
    python benchmarks/trial_costs.py /tmp/b
    python benchmarks/trial_costs.py results --long 2
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

from gripopt.search.store import Store


def measure(store_path: str | Path) -> list[dict]:
    """One row per (evaluation, variant): its family, key, trials, simulated s and wall s
    of each trial."""
    groups: dict[tuple[str, int], dict] = {}
    with Store(store_path) as store:
        for key in store.evaluation_keys():
            family = (store.get_evaluation(key) or {}).get("design", {}).get("family", "?")
            for trial in store.get_trials(key):
                row = groups.setdefault(
                    (key, int(trial["variant"])),
                    {
                        "family": family,
                        "key": key,
                        "variant": int(trial["variant"]),
                        "sim": [],
                        "wall": [],
                    },
                )
                row["sim"].append(float(trial["sim_time"]))
                row["wall"].append(float(trial["wall_time"]))
    return list(groups.values())


def long_share(rows: list[dict], long: float) -> dict:
    """The trials simulating more than ``long`` s: how many, and their share of the wall
    time of all the trials."""
    sims = [(s, w) for row in rows for s, w in zip(row["sim"], row["wall"])]
    total = sum(w for _, w in sims)
    picked = [(s, w) for s, w in sims if s > long]
    return {
        "n_trials": len(sims),
        "n_long": len(picked),
        "wall_s": total,
        "long_wall_s": sum(w for _, w in picked),
        "share": sum(w for _, w in picked) / total if total else 0.0,
    }


def format_rows(rows: list[dict], long: float) -> str:
    lines = ["family | key | variant | trials | simulated s, mean (max) | wall ms a trial"]
    for row in rows:
        n = len(row["sim"])
        lines.append(
            f"{row['family']} | {row['key'][:8]} | {row['variant']} | {n} | "
            f"{sum(row['sim']) / n:.2f} ({max(row['sim']):.2f}) | {1e3 * sum(row['wall']) / n:.0f}"
        )
    counts = collections.Counter(row["family"] for row in rows)
    share = long_share(rows, long)
    lines.append(
        f"{share['n_long']} of {share['n_trials']} trials simulate more than {long:g} s; they "
        f"take {share['long_wall_s']:.1f} of the trials' {share['wall_s']:.1f} s of wall "
        f"time ({100 * share['share']:.0f} %); rows per family: {dict(counts)}"
    )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("store", help="a result store: a directory or a gripopt.sqlite file")
    parser.add_argument(
        "--long", type=float, default=3.0, help="s simulated that counts as long (%(default)s)"
    )
    args = parser.parse_args(argv)
    sys.stdout.write(format_rows(measure(args.store), args.long))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
