#!/usr/bin/env bash
# docs/results.md's ETH table of baselines and the ceiling ladder: every planner, both companion modes, both kinds
# of pedestrians, 300 trials, seed 0 (the same trials for every row). One JSON report per row into OUT.
# Usage: docs/baselines/eth.sh OUT [DATA]   (about 35 minutes on 2 cores; the search rows take most of it)
# CROWDS="reactive" docs/baselines/eth.sh OUT runs only the rows with people who react (default: replay reactive).
set -euo pipefail
out=${1:?usage: eth.sh OUT [DATA]}
data=${2:-${RPL_DATA_DIR:-../shared/datasets}}
mkdir -p "$out"
cargo build -q --release -p rpl-train
bin=target/release/rpl-train
for crowd in ${CROWDS:-replay reactive}; do
  for mode in scn solo; do
    for row in straight orca orca-robot search-true-future search-true-future-view search-cv-all search-cv-view search-standing-view policy policy-orca policy-search; do
      case $row in
        orca-robot) args=(--planner orca --orca-sensing robot) ;;
        policy) args=(--planner policy --policy core/policies/paper-seed0.rplw) ;;
        policy-orca) args=(--planner policy-orca) ;;
        *) args=(--planner "$row") ;;
      esac
      "$bin" eval --data "$data" --scene eth "${args[@]}" --mode "$mode" --pedestrians "$crowd" \
        --trials 300 --seed 0 --json > "$out/$crowd-$mode-$row.json"
      echo "$crowd $mode $row"
    done
  done
done
