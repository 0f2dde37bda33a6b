#!/usr/bin/env bash
# Training and evaluation over MPI (docs/cluster.md): the same bits on 1, 2 and 3 processes, a
# run resumed on another number, and clear errors that keep the last checkpoint good.
# Usage: tests/mpi/check.sh RPL_TRAIN [PLAIN_RPL_TRAIN]   (RPL_TRAIN built with --features mpi; needs Open MPI's
# mpirun; PLAIN_RPL_TRAIN, a build without the feature, is checked to refuse running under mpirun)
# Runs on the embedded corridor scene (no data needed); about a minute on 2 cores. .ci/run calls it.
set -euo pipefail
bin=$(realpath "${1:?usage: check.sh RPL_TRAIN (built with --features mpi) [PLAIN_RPL_TRAIN]}")
plain=${2:+$(realpath "$2")}
root=()
[ "$(id -u)" = 0 ] && root=(--allow-run-as-root)
mpi() { local n=$1; shift; mpirun "${root[@]}" --oversubscribe -np "$n" "$@"; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
# log.csv without its last column (the wall-clock seconds).
log() { sed 's/,[^,]*$//' "$1/log.csv"; }
same_run() {
  cmp -s "$1/checkpoint.bin" "$2/checkpoint.bin" || fail "$2's checkpoint differs from $1's"
  diff <(log "$1") <(log "$2") >/dev/null || fail "$2's log differs from $1's"
}
common=(--scenes corridor --batch-steps 3000 --seed 3 --shards 3)

echo "-- one run on 1, 2 and 3 processes"
"$bin" train --out "$work/n1" --iterations 3 --threads 2 "${common[@]}" 2>/dev/null
for n in 2 3; do
  mpi "$n" "$bin" train --out "$work/n$n" --iterations 3 --threads 1 "${common[@]}" 2>/dev/null
  same_run "$work/n1" "$work/n$n"
done

echo "-- a run started on 2 processes and resumed on 3"
mpi 2 "$bin" train --out "$work/r" --iterations 2 --threads 1 "${common[@]}" 2>/dev/null
mpi 3 "$bin" train --resume "$work/r" --iterations 3 --threads 1 2>/dev/null
same_run "$work/n1" "$work/r"

echo "-- an evaluation on 1, 2 and 3 processes"
report() { python3 -c 'import json,sys; d=json.load(sys.stdin); d.pop("decision_ms_per_step"); print(json.dumps(d, sort_keys=True))'; }
args=(eval --scene corridor --planner policy --policy "$work/n1/policy.rplw" --mode scn --trials 30 --seed 1 --json)
"$bin" "${args[@]}" 2>/dev/null | report > "$work/eval1.json"
for n in 2 3; do
  mpi "$n" "$bin" "${args[@]}" 2>/dev/null | report > "$work/eval$n.json"
  cmp -s "$work/eval1.json" "$work/eval$n.json" || fail "the report on $n processes differs"
done

echo "-- more processes than shards: refused"
if out=$(mpi 4 "$bin" train --out "$work/four" --iterations 1 --threads 1 "${common[@]}" 2>&1); then
  fail "4 processes on 3 shards ran"
fi
grep -q "4 processes for a run of 3 shards" <<<"$out" || fail "no clear error for too many processes: $out"

echo "-- another build on one rank: refused"
cp "$bin" "$work/other-build"
printf 'x' >> "$work/other-build"
if out=$(mpirun "${root[@]}" --oversubscribe -np 1 "$bin" train --out "$work/mixed" --iterations 1 "${common[@]}" \
    : -np 1 "$work/other-build" train --out "$work/mixed" --iterations 1 "${common[@]}" 2>&1); then
  fail "two builds ran one run"
fi
grep -q "runs another build of rpl-train" <<<"$out" || fail "no clear error for a mismatched build: $out"

if [ -n "$plain" ]; then
  echo "-- a build without MPI under mpirun: refused"
  if out=$(mpi 2 "$plain" train --out "$work/plain" --iterations 1 "${common[@]}" 2>&1); then
    fail "a build without MPI ran under mpirun"
  fi
  grep -q "built without MPI" <<<"$out" || fail "no clear error for a build without MPI: $out"
  [ ! -e "$work/plain" ] || fail "the refused run left a directory"
fi

echo "-- a rank killed mid-run: the job ends, the last checkpoint resumes bit-identically"
long=(--scenes corridor --batch-steps 20000 --seed 4 --shards 2)
mpi 2 "$bin" train --out "$work/killed" --iterations 40 --threads 1 "${long[@]}" >"$work/killed.out" 2>&1 &
job=$!
for _ in $(seq 600); do
  [ -f "$work/killed/log.csv" ] && [ "$(wc -l < "$work/killed/log.csv")" -ge 3 ] && break
  sleep 0.1
done
# The ranks are the processes whose command line begins with the binary (mpirun's begins with mpirun).
victim=$(pgrep -f "^$bin train --out $work/killed" | tail -1)
[ -n "$victim" ] || fail "no rank to kill"
kill -9 "$victim"
if wait "$job"; then fail "the job went on without a rank"; fi
grep -q "exited on signal 9" "$work/killed.out" || fail "mpirun did not say which rank died: $(cat "$work/killed.out")"
done_rows=$(($(wc -l < "$work/killed/log.csv") - 1))
[ "$done_rows" -ge 2 ] || fail "no iteration was saved before the kill"
"$bin" train --resume "$work/killed" --iterations $((done_rows + 1)) --threads 2 2>/dev/null
"$bin" train --out "$work/straight" --iterations $((done_rows + 1)) --threads 2 "${long[@]}" 2>/dev/null
same_run "$work/straight" "$work/killed"
echo "MPI checks passed (run, resume, evaluation on 1-3 processes; too many processes; another build; a build without MPI; a dead rank)"
