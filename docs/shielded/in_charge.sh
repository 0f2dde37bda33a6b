#!/usr/bin/env bash
# Who sets the robot's command behind its two filters: the runtime (rpl-robot's, on emulated devices) in ETH
# episodes 0..N-1 of seed S, SCN and solo; per mode the share of control periods the policy, ORCA's filter or the
# search set (`/action.in_charge`), over all periods with the policy running, and split by how the episode ended;
# then per mode how the episodes ended.
# Usage: docs/shielded/in_charge.sh OUT [N] [SEED] [DATA] [PEDESTRIANS (replay, human, reactive)]
set -euo pipefail
out=${1:?usage: in_charge.sh OUT [N] [SEED] [DATA] [PEDESTRIANS]}
n=${2:-40}
seed=${3:-1}
data=${4:-${RPL_DATA_DIR:-../shared/datasets}}
people=${5:-replay}
mkdir -p "$out"
cargo build -q --release -p rpl-tools
bin=target/release/rpl-tools
for mode in scn solo; do
  for k in $(seq 0 $((n - 1))); do
    f="$out/eth-$mode-$k.mcap"
    # How the episode ended: the world's code (RG, HP, ...), or the runtime's stop while the world ran on
    # (GoalReached: the runtime's own goal radius is the wider).
    line=$("$bin" sim --scene eth --data "$data" --mode "$mode" --pedestrians "$people" --seed "$seed" --episode "$k" --record "$f" 2>/dev/null \
      | grep 'control periods' || true)
    end=$(echo "$line" | grep -o 'world: [A-Z][A-Z]*' | sed 's/world: //' || true)
    [ -n "$end" ] || end=$(echo "$line" | grep -o 'runtime: [A-Za-z]*' | sed 's/runtime: //' || true)
    [ -n "$end" ] || end=unknown
    "$bin" mcap dump "$f" /action | grep -o '"in_charge":"[a-z]*"' | sed 's/"in_charge":"//; s/"//' \
      | sort | uniq -c | awk -v m="$mode" -v k="$k" -v e="$end" '{print m, k, e, $2, $1}'
  done
done > "$out/in_charge.txt"
awk '$4 != "stopped" && $4 != "aligning" { n[$1" "$4] += $5; t[$1] += $5; ne[$1" "$3" "$4] += $5; te[$1" "$3] += $5 }
  END {
    for (k in n) { split(k, a, " "); printf "%s all %s %.1f%%\n", a[1], a[2], 100 * n[k] / t[a[1]] }
    for (k in ne) { split(k, a, " "); printf "%s %s %s %.1f%% (of %d periods)\n", a[1], a[2], a[3], 100 * ne[k] / te[a[1]" "a[2]], te[a[1]" "a[2]] }
  }' "$out/in_charge.txt" | sort
echo "episodes by end:"
awk '{print $1, $2, $3}' "$out/in_charge.txt" | sort -u | awk '{print $1, $3}' | sort | uniq -c
