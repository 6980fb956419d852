#!/usr/bin/env bash
# Objective and indices of three magnet designs under three seeds (docs/quality.md).
# Run from the repository root: bash docs/ranking.sh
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
