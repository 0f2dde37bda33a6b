#!/usr/bin/env bash
# One planner's cells on held-out ETH, 300 trials per mode: SCN and solo, with replayed and with human-like
# people (CROWDS="replay human reactive" adds people who react). One JSON report per cell into
# OUT/NAME-PEDESTRIANS-MODE.json. SEED is the evaluation seed (default 0, a tuning seed); extra arguments after
# the policy go to every `rpl-train eval` (e.g. --orca-sensing robot).
# Usage: [SEED=S] [CROWDS=...] docs/shielded/cells.sh OUT NAME PLANNER [POLICY.rplw|-] [EVAL OPTIONS...]
#   (from the repository's root)
set -euo pipefail
out=${1:?usage: cells.sh OUT NAME PLANNER [POLICY|-] [OPTIONS...]}; name=${2:?}; planner=${3:?}; policy=${4:--}
shift 3; [ $# -gt 0 ] && shift
data=${RPL_DATA_DIR:-../shared/datasets}
seed=${SEED:-0}
mkdir -p "$out"
bin=${RPL_TRAIN:-target/release/rpl-train}
extra=("$@")
[ "$policy" != "-" ] && extra+=(--policy "$policy")
for crowd in ${CROWDS:-replay human}; do
  for mode in scn solo; do
    "$bin" eval --data "$data" --scene eth --planner "$planner" "${extra[@]}" --mode "$mode" \
      --pedestrians "$crowd" --trials 300 --seed "$seed" --json > "$out/$name-$crowd-$mode.json"
    echo "$name $crowd $mode"
  done
done
