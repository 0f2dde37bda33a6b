#!/usr/bin/env bash
# One planner's four cells on held-out ETH, evaluation seed 0, 300 trials per mode: SCN and solo, with replayed
# and with human-like people. One JSON report per cell into OUT/NAME-PEDESTRIANS-MODE.json.
# Usage: docs/shielded/cells.sh OUT NAME PLANNER [POLICY.rplw]   (from the repository's root)
set -euo pipefail
out=${1:?usage: cells.sh OUT NAME PLANNER [POLICY]}; name=${2:?}; planner=${3:?}; policy=${4:-}
data=${RPL_DATA_DIR:-../shared/datasets}
mkdir -p "$out"
bin=${RPL_TRAIN:-target/release/rpl-train}
extra=()
[ -n "$policy" ] && extra=(--policy "$policy")
for crowd in replay human; do
  for mode in scn solo; do
    "$bin" eval --data "$data" --scene eth --planner "$planner" "${extra[@]}" --mode "$mode" \
      --pedestrians "$crowd" --trials 300 --seed 0 --json > "$out/$name-$crowd-$mode.json"
    echo "$name $crowd $mode"
  done
done
