#!/usr/bin/env bash
# Objective and indices of three magnet designs under three seeds (docs/quality.md).
# Run from the repository root: bash benchmarks/ranking.sh
set -euo pipefail
out=$(mktemp -d)
for seed in 1 2 3; do
  for design in "flat:d=0mm,w=0mm" "paper:d=1mm,w=2.4mm,alpha1=90deg,alpha2=110deg" \
                "deepV:d=5mm,w=0mm,alpha1=90deg,alpha2=90deg"; do
    name=${design%%:*}
    gripopt evaluate tasks/magnet.yaml --seed "$seed" --design "${design#*:}" \
      --json "$out/$name-$seed.json" > /dev/null
    python3 - "$out/$name-$seed.json" "$name" "$seed" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
i = d["indices"]
print(f"seed {sys.argv[3]}  {sys.argv[2]:<6} f={d['objective']:.3f}  S={i['S']:.3f} "
      f"A={i['A']:.3f} W={i['W']:.3f}  success={d['counts']['success']}/{d['n_trials']}")
PY
  done
done
# The totals of docs/quality.md: the smallest gap in f between neighbours of the ranking
# on any seed, and the largest seed-to-seed spread of one design.
python3 - "$out" <<'PY'
import json, pathlib, sys
f = {}
for path in pathlib.Path(sys.argv[1]).glob("*.json"):
    name, seed = path.stem.rsplit("-", 1)
    f.setdefault(name, {})[seed] = json.loads(path.read_text())["objective"]
order = ["deepV", "paper", "flat"]
seeds = sorted(f["flat"])
holds = all(f[a][s] > f[b][s] for s in seeds for a, b in zip(order, order[1:]))
gap = min(f[a][s] - f[b][s] for s in seeds for a, b in zip(order, order[1:]))
spread = max(max(v.values()) - min(v.values()) for v in f.values())
print(f"ranking deepV > paper > flat on every seed: {holds}; smallest gap in f {gap:.3f}; "
      f"largest seed-to-seed spread of one design {spread:.3f}")
PY
