#!/usr/bin/env bash
# The cooldown sweep of docs/cerebrum.md: T_long:T_short = 2:1 and 4:1 on the first 100 paired ObjectNav
# episodes of benchmarks/cerebrum_table.sh (3:1 is the default there, 0:0 is its no_cooldown row).
# Results go to benchmarks/results/cooldown_sweep/ and are grouped apart from the defaults:
#   python -m navcore.evaluate benchmarks/results/*.json benchmarks/results/cooldown_sweep/*.json
set -euo pipefail
cd "$(dirname "$0")/.."
FSUNAV=${FSUNAV:-.venv/bin/fsunav}
WORKERS=${WORKERS:-2}
OUT=${OUT:-benchmarks/results/cooldown_sweep}
mkdir -p "$OUT"
for cd in 4:1 2:1; do
    for seeds in 1000:1025 1030:1105; do
        a=${seeds%%:*} b=${seeds##*:}
        out="$OUT/objectnav_cd${cd/:/_}_${a}-$((b - 1)).json"
        if [[ -f "$out" ]]; then echo "have $out"; continue; fi
        "$FSUNAV" eval --task objectnav --seeds "$seeds" --per-scene 1 --vlm sim --vlm-preset default \
            --cooldown "$cd" --workers "$WORKERS" --out "$out.part" > "$out.log" 2>&1
        mv "$out.part" "$out" && rm -f "$out.log"
        echo "wrote $out"
    done
done
