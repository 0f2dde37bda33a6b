#!/usr/bin/env bash
# The robot's runtime on emulated devices (rpl-tools sim), N episodes of one scene and mode, behind each of its
# filters (FILTERS, default "orca none"): SCENE MODE N [extra rpl-tools sim args]. Prints the outcome counts of
# each: the world's (RG, HP, ...), or "uwb-goal" when the runtime stopped at the goal by its UWB estimate before
# the world's 0.8 m (the truth 0.8-0.9 m away). Run from the repository root after
# `cargo build --release -p rpl-tools` (RPL_TOOLS, RPL_DATA_DIR, SEED override the defaults).
set -uo pipefail
scene=$1; mode=$2; n=$3; shift 3
T=${RPL_TOOLS:-target/release/rpl-tools}
for filter in ${FILTERS:-orca none}; do
  flag="--filter $filter"
  for k in $(seq 0 $((n-1))); do
    line=$($T sim --data ${RPL_DATA_DIR:-../shared/datasets} --scene $scene --mode $mode --seed ${SEED:-0} --episode $k $flag "$@" 2>&1 | tail -1)
    case "$line" in
      *"world: still running; runtime: GoalReached"*) echo uwb-goal ;;
      *"world: still running"*) echo "still-running" ;;
      *) echo "$line" | grep -o 'world: [A-Z]*' | cut -c8- ;;
    esac
  done | sort | uniq -c | awk '{printf "%s %s, ", $2, $1}' | sed "s/^/$scene $mode filter=$filter: /"; echo
done
