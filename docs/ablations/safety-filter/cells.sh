#!/usr/bin/env bash
# The six acceptance cells (ETH replay/reactive x scn/solo, corridor scn/solo), 300 trials, seed 0, as JSON reports
# into OUTDIR and one table row: OUTDIR PLANNER [extra eval args]. Run from the repository root after
# `cargo build --release -p rpl-train` (RPL_TRAIN, RPL_DATA_DIR, THREADS override the defaults).
set -euo pipefail
out=$1; planner=$2; shift 2
mkdir -p "$out"
B=${RPL_TRAIN:-target/release/rpl-train}; D=${RPL_DATA_DIR:-../shared/datasets}
for crowd in replay reactive; do for mode in scn solo; do
  $B eval --data $D --scene eth --planner "$planner" --mode $mode --pedestrians $crowd --trials 300 --seed 0 --threads ${THREADS:-1} --json "$@" > "$out/eth-$crowd-$mode.json"
done; done
for mode in scn solo; do
  $B eval --data $D --scene corridor --planner "$planner" --mode $mode --trials 300 --seed 0 --threads ${THREADS:-1} --json "$@" > "$out/corridor-$mode.json"
done
python3 "$(dirname "$0")/cells.py" "$out"
