#!/usr/bin/env bash
# The acceptance rows on held-out ETH for one evaluation seed (one not used while developing), 300
# trials per mode, the same trials for every row: the candidate and the shipped network behind both filters,
# the filters alone (straight behind both), ORCA with the robot's sensor behind the search filter and alone;
# replayed, human-like and reacting people, SCN and solo; then the candidate in the corridor.
# Usage: docs/shielded/acceptance.sh OUT SEED CANDIDATE.rplw   (from the repository's root)
set -euo pipefail
out=${1:?usage: acceptance.sh OUT SEED CANDIDATE}; seed=${2:?}; candidate=${3:?}
here=$(dirname "$0")
export SEED=$seed CROWDS="replay human reactive"
"$here/cells.sh" "$out" candidate policy-orca-search "$candidate"
"$here/cells.sh" "$out" shipped policy-orca-search core/policies/companion-solo-seed0.rplw
"$here/cells.sh" "$out" straight-orca-search straight-orca-search -
"$here/cells.sh" "$out" orca-search-robot orca-search - --orca-sensing robot
"$here/cells.sh" "$out" orca-robot orca - --orca-sensing robot
bin=${RPL_TRAIN:-target/release/rpl-train}
for mode in scn solo; do
  "$bin" eval --scene corridor --planner policy-orca-search --policy "$candidate" --mode $mode --trials 300 \
    --seed "$seed" --json > "$out/candidate-corridor-$mode.json"
  echo "candidate corridor $mode"
done
