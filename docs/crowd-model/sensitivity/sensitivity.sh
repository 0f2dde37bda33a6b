#!/usr/bin/env bash
# The shipped human-like model with one regular-profile parameter moved at a time, evaluated by the fit's protocol:
#   docs/crowd-model/sensitivity/sensitivity.sh OUT KEY=VALUE...      (RPL_DATA_DIR: the crowd data; default ../shared/datasets)
# The scared profile keeps its factors (its distances scale with the regular one's). Prints, per variant, ADE (m) / KS of
# minimum distances on the training scenes pooled, ETH held out, then each training scene (profiles drawn, seed 0).
set -euo pipefail
out=$1; shift; mkdir -p "$out"
here=$(cd "$(dirname "$0")/../../.." && pwd)
data=${RPL_DATA_DIR:-$here/../shared/datasets}
model=$here/docs/crowd-model/time-to-collision/model.json
bin=$here/target/release/rpl-train
[ -x "$bin" ] || (cd "$here" && cargo build -q --release -p rpl-train)
echo "| variant | training ADE / KS | ETH ADE / KS | hotel | zara01 | zara02 | zara03 | students001 | students003 |"
echo "|---|---|---|---|---|---|---|---|---|"
for kv in shipped "$@"; do
  f=$out/$kv.json
  python3 - "$model" "$kv" "$f" <<'P'
import json, sys
m = json.load(open(sys.argv[1]))
if sys.argv[2] != 'shipped':
    k, v = sys.argv[2].split('='); v = float(v); r = m['regular'][k]
    m['regular'][k] = v
    # The scared profile's distances are the regular one's times its factors; its other parameters are the regular's.
    if k in ('clearance', 'free_clearance', 'range', 'force_range'):
        m['scared'][k] = round(m['scared'][k] * v / r, 2) if r else v
    else:
        m['scared'][k] = v
json.dump(m, open(sys.argv[3], 'w'), indent=2)
P
  "$bin" fit-crowd --data "$data" --out "$out/$kv" --evaluate "$f" >/dev/null 2>&1
  grep "fitted (profiles" "$out/$kv/table.md" | awk -F'|' -v n="$kv" '{c[NR]=sprintf("%.3f / %.3f", $3, $6)} END {printf "| %s |", n; for (i=1;i<=NR;i++) printf " %s |", c[i]; print ""}'
done
