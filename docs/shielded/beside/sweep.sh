#!/usr/bin/env bash
# ORCA with the robot's sensor behind the search filter, heading for a place beside the companion (--orca-beside
# LATERAL,AHEAD), against the filters driving straight and the shipped robot: ETH SCN, 300 trials on each of the
# tuning seeds 1-9.   [PLACES="L,A ..."] docs/shielded/beside/sweep.sh OUT [replay|human], then table.py OUT
set -euo pipefail
out=$1; peds=${2:-replay}; mkdir -p "$out"
here=$(cd "$(dirname "$0")/../../.." && pwd)
data=${RPL_DATA_DIR:-$here/../shared/datasets}
bin=$here/target/release/rpl-train
[ -x "$bin" ] || (cd "$here" && cargo build -q --release -p rpl-train)
run() { # run NAME PLANNER-OPTIONS...: one JSON a seed, the per-trial rows dropped
  local name=$1; shift
  for s in 1 2 3 4 5 6 7 8 9; do
    f=$out/$name-s$s.json
    [ -s "$f" ] || "$bin" eval --data "$data" --mode scn --pedestrians "$peds" --trials 300 --seed $s --json "$@" 2>/dev/null |
      python3 -c "import json,sys; d=json.load(sys.stdin); d.pop('per_trial'); print(json.dumps(d))" > "$f"
  done
}
run straight --planner straight-orca-search
run shipped --planner policy-orca-search
run orca --planner orca-search --orca-sensing robot
# PLACES="L,A ...": only these places (the human-like table's six); by default the grid and four places more.
grid=$(for l in 0 0.4 0.8 1.2; do for a in -1.0 -0.5 0 0.5 1.0; do echo $l,$a; done; done; echo 1.0,0.5 1.0,1.0 1.0,1.5 0.8,1.5)
for la in ${PLACES:-$grid}; do
  run beside-${la%,*}-${la#*,} --planner orca-search --orca-sensing robot --orca-beside $la
done
