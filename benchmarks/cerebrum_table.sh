#!/usr/bin/env bash
# Every row of the cerebrum results table (README, docs/cerebrum.md), in the order they matter for the
# targets of issue 4. Each run writes benchmarks/results/<task>_<ablation>_<first>-<last>.json;
# `python -m navcore.evaluate benchmarks/results/*.json` merges them into the table and the target checks.
#
#   bash benchmarks/cerebrum_table.sh            # everything (about 50 min with 2 workers on 2 cores)
#   ONLY=objectnav bash benchmarks/cerebrum_table.sh
#
# House seeds 1000-1209; none was used while developing (tuning used 0-10, 100-112, 200-212, 2000-2089).
set -euo pipefail
cd "$(dirname "$0")/.."
FSUNAV=${FSUNAV:-.venv/bin/fsunav}
WORKERS=${WORKERS:-2}
OUT=${OUT:-benchmarks/results}
ONLY=${ONLY:-}
mkdir -p "$OUT"

run() {  # task ablation first:end(exclusive)
    local task=$1 ablation=$2 seeds=$3
    [[ -n "$ONLY" && "$ONLY" != "$task" ]] && return 0
    local a=${seeds%%:*} b=${seeds##*:}
    local out="$OUT/${task}_${ablation}_${a}-$((b - 1)).json"
    if [[ -f "$out" ]]; then echo "have $out"; return 0; fi
    "$FSUNAV" eval --task "$task" --seeds "$seeds" --per-scene 1 --vlm sim --vlm-preset default \
        --ablation "$ablation" --workers "$WORKERS" --out "$out.part" > "$out.log" 2>&1
    mv "$out.part" "$out" && rm -f "$out.log"
    echo "wrote $out"
}

ON_SEEDS=(1000:1025 1030:1105 1110:1210)  # 200 episodes
for abl in none no_cooldown frontier_only; do
    for s in "${ON_SEEDS[@]}"; do run objectnav "$abl" "$s"; done
done
for task in iin textnav ovon; do  # 100 episodes each
    for s in 1000:1025 1030:1055 1060:1110; do run "$task" none "$s"; done
done
for s in 1000:1015 1030:1045; do run iin single_stage "$s"; done
for s in 1000:1015 1030:1045 1060:1080; do run textnav single_stage "$s"; done
for s in 1000:1025 1030:1105; do run objectnav no_waypoints "$s"; done
run objectnav single_stage 1000:1015
