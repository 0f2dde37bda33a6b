#!/usr/bin/env bash
# Who sets the robot's command behind its two filters: the runtime (rpl-robot's, on emulated devices) in ETH
# episodes 0..N-1 of seed S, SCN and solo; per mode the share of control periods the policy, ORCA's filter or the
# search set (`/action.in_charge`), over all periods with the policy running, and split by how the episode ended.
# Usage: docs/shielded/in_charge.sh OUT [N] [SEED] [DATA]
set -euo pipefail
out=${1:?usage: in_charge.sh OUT [N] [SEED] [DATA]}
n=${2:-40}
seed=${3:-1}
data=${4:-${RPL_DATA_DIR:-../shared/datasets}}
mkdir -p "$out"
cargo build -q --release -p rpl-tools
bin=target/release/rpl-tools
for mode in scn solo; do
  for k in $(seq 0 $((n - 1))); do
    f="$out/eth-$mode-$k.mcap"
    end=$("$bin" sim --scene eth --data "$data" --mode "$mode" --seed "$seed" --episode "$k" --record "$f" 2>/dev/null \
      | tail -1 | grep -o 'world: [A-Z][A-Z]*' | sed 's/world: //' || true)
    [ -n "$end" ] || end=stop
    "$bin" mcap dump "$f" /action | grep -o '"in_charge":"[a-z]*"' | sed 's/"in_charge":"//; s/"//' \
      | sort | uniq -c | awk -v m="$mode" -v k="$k" -v e="$end" '{print m, k, e, $2, $1}'
  done
done > "$out/in_charge.txt"
awk '$4 != "stopped" && $4 != "aligning" { n[$1" "$4] += $5; t[$1] += $5; ne[$1" "$3" "$4] += $5; te[$1" "$3] += $5 }
  END {
    for (k in n) { split(k, a, " "); printf "%s all %s %.1f%%\n", a[1], a[2], 100 * n[k] / t[a[1]] }
    for (k in ne) { split(k, a, " "); printf "%s %s %s %.1f%% (of %d periods)\n", a[1], a[2], a[3], 100 * ne[k] / te[a[1]" "a[2]], te[a[1]" "a[2]] }
  }' "$out/in_charge.txt" | sort
