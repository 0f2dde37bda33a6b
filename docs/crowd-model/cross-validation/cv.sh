#!/usr/bin/env bash
# Leave one training scene out: each avoidance rule fitted on the other five training scenes (from its start:
# the ORCA rule from the built-in START, the time-to-collision rule from docs/crowd-model/time-to-collision/start.json,
# the social force from its published parameters; ttc-speed: the time-to-collision rule with the clearance's growth
# with walking speed fitted too, `--speed-berth`) and tabled on the one left out. One fit's output per rule and
# scene into OUT/RULE-SCENE/ (and its log beside it); `docs/crowd-model/cross-validation/table.py OUT` tables them.
# Usage (from the repository's root): [RULES="orca ttc sf ttc-speed"] docs/crowd-model/cross-validation/cv.sh OUT [DATA]
set -euo pipefail
out=${1:?usage: cv.sh OUT [DATA]}
data=${2:-${RPL_DATA_DIR:-../shared/datasets}}
bin=${RPL_TRAIN:-target/release/rpl-train}
mkdir -p "$out"
for scene in hotel zara01 zara02 zara03 students001 students003; do
  for rule in ${RULES:-orca ttc sf ttc-speed}; do
    case $rule in
      orca) start=() ;;
      ttc) start=(--start docs/crowd-model/time-to-collision/start.json) ;;
      ttc-speed) start=(--start docs/crowd-model/time-to-collision/start.json --speed-berth) ;;
      sf) start=(--start docs/crowd-model/social-force/published-start.json) ;;
    esac
    [ -s "$out/$rule-$scene/fit.json" ] && continue
    "$bin" fit-crowd --data "$data" --out "$out/$rule-$scene" "${start[@]}" --hold-out "$scene" > "$out/$rule-$scene.log"
    echo "$rule $scene"
  done
done
