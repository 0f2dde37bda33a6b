#!/usr/bin/env bash
# Runs every fuzz target for SECONDS each (default 10: CI's budget) from its kept corpus, without a sanitizer
# (the code under test is safe Rust: what a fuzzer finds there is a panic, an abort on allocation or a
# failed property). New inputs go to a scratch corpus, not the kept one; a crash stops the script with the
# input saved under tests/fuzz/artifacts/TARGET/. Run from anywhere: tests/fuzz/run.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")"
seconds=${1:-10}
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=($(ls fuzz_targets | sed 's/\.rs$//'))
cargo +nightly fuzz build -s none
source ./seeds_of.sh
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
for t in "${targets[@]}"; do
  mkdir -p "$scratch/$t" "corpus/$t"
  # -rss_limit_mb: a parser that allocates what a length field says is a crash, not a slow run.
  if ! cargo +nightly fuzz run -s none "$t" "$scratch/$t" "corpus/$t" $(seeds_of "$t") -- \
    -max_total_time="$seconds" -max_len=400000 -rss_limit_mb=2048 -print_final_stats=1 2>&1 |
    grep -E '^stat::(number_of_executed_units|peak_rss_mb)|^Done|panicked|ERROR|SUMMARY|assert|left|right' |
    sed "s/^/$t: /"; then
    echo "$t: crashed; the input is in tests/fuzz/artifacts/$t/"
    exit 1
  fi
done
