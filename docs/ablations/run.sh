#!/usr/bin/env bash
# One row of docs/ablations.md: a 150-iteration run on the six training scenes, then its deterministic policy on
# held-out ETH (300 trials, seed 0) in both modes with replayed and with reacting people, one JSON per cell.
# Usage: docs/ablations/run.sh RUN SEED [TRAIN OPTIONS...]   e.g. docs/ablations/run.sh /tmp/censored 0 --likelihood censored
# (about 8 minutes on 2 cores). ITERATIONS=N overrides the 150.
set -euo pipefail
run=${1:?usage: run.sh RUN SEED [TRAIN OPTIONS...]}
seed=${2:?usage: run.sh RUN SEED [TRAIN OPTIONS...]}
shift 2
data=${RPL_DATA_DIR:-../shared/datasets}
cargo build -q --release -p rpl-train
bin=target/release/rpl-train
if [ -f "$run/checkpoint.bin" ]; then
  "$bin" train --data "$data" --resume "$run" --iterations "${ITERATIONS:-150}" --threads 2
else
  "$bin" train --data "$data" --out "$run" --seed "$seed" --iterations "${ITERATIONS:-150}" --threads 2 "$@"
fi
for crowd in replay reactive; do
  for mode in scn solo; do
    "$bin" eval --data "$data" --scene eth --planner policy --policy "$run/policy.rplw" --mode "$mode" \
      --pedestrians "$crowd" --trials 300 --seed 0 --json > "$run/eth-$crowd-$mode.json"
  done
done
