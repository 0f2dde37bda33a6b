#!/usr/bin/env bash
# A longer campaign: each target for SECONDS (default 600) from its kept corpus into OUT/TARGET, then the new
# inputs that add coverage merged into the kept corpus (libFuzzer's -merge=1: a minimised union). Prints per
# target the executions, the coverage (libFuzzer's cov: edges, ft: features) and whether it crashed.
# Usage: tests/fuzz/campaign.sh OUT [SECONDS] [TARGET...]   (docs/fuzzing.md has the last campaign's counts)
set -uo pipefail
cd "$(dirname "$0")"
out=${1:?usage: campaign.sh OUT [SECONDS] [TARGET...]}
seconds=${2:-600}
shift 2 || shift $#
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=($(ls fuzz_targets | sed 's/\.rs$//'))
cargo +nightly fuzz build -s none || exit 1
source ./seeds_of.sh
for t in "${targets[@]}"; do
  mkdir -p "$out/$t" "corpus/$t"
  cargo +nightly fuzz run -s none "$t" "$out/$t" "corpus/$t" $(seeds_of "$t") -- \
    -max_total_time="$seconds" -max_len=400000 -rss_limit_mb=2048 -print_final_stats=1 > "$out/$t.log" 2>&1
  status=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$out/$t.log" | grep -o '[0-9]*$')
  cov=$(grep -E '^#[0-9]+' "$out/$t.log" | grep -o 'cov: [0-9]* ft: [0-9]*' | tail -1)
  echo "$t: status $status, executions $execs, $cov, crashes $(ls "artifacts/$t" 2>/dev/null | wc -l)"
  if [ $status -eq 0 ]; then
    cargo +nightly fuzz run -s none "$t" "corpus/$t" "$out/$t" -- -merge=1 -max_len=400000 > "$out/$t.merge.log" 2>&1
  fi
done
