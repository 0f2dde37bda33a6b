#!/usr/bin/env bash
# Seeds corpus/<target>/ from the project's encoders (examples/seeds.rs), the real device captures in
# ../shared/protocols/captures, the test fixtures, the shipped policy files, a training checkpoint and a robot
# recording (read in place by run.sh); then minimises each corpus (cargo fuzz cmin). Run from the repository: tests/fuzz/seed.sh [SHARED]
set -euo pipefail
cd "$(dirname "$0")"
shared=${1:-../../../shared}
caps=$shared/protocols/captures
rm -rf corpus
cargo +nightly run -q --release --example seeds -- corpus
# Stream decoders' seeds start with a 0 byte: no piece sizes (src/lib.rs).
stream() { mkdir -p "corpus/$1"; { printf '\0'; cat "$2"; } > "corpus/$1/$3"; }
for f in "$caps"/hokuyo/*.bin ../../robot-runtime/tests/fixtures/hokuyo_*.bin; do
  stream hokuyo_reply "$f" "capture-$(basename "$f" .bin)"
done
for f in "$caps"/kobuki/*.bin ../../robot-runtime/tests/fixtures/kobuki_*.bin; do
  stream kobuki_feedback "$f" "capture-$(basename "$f" .bin)"
done
# The DWM1001 API guide's examples: its TLV byte strings ("40 01 00 ...") and its shell lines.
python3 - "$caps/uwb/dwm1001_api_guide_examples.txt" <<'PY'
import re, sys, os
text = open(sys.argv[1], encoding="utf-8", errors="replace").read().splitlines()
os.makedirs("corpus/uwb", exist_ok=True)
k = 0
for line in text:
    hexes = re.findall(r"\b[0-9a-fA-F]{2}\b", line)
    if len(hexes) >= 3 and re.fullmatch(r"[\s0-9a-fA-Fx:,>\-]*", line.split(":")[-1]):
        open(f"corpus/uwb/tlv-{k}", "wb").write(bytes(int(h, 16) for h in hexes)); k += 1
    elif line.strip():
        open(f"corpus/uwb/shell-{k}", "wb").write(b"\0" + line.strip().encode() + b"\r\n"); k += 1
PY
# The large seeds (policy files, a checkpoint, recordings) are not copied: run.sh reads them where they are.
for t in $(ls corpus); do
  cargo +nightly fuzz cmin -s none "$t" "corpus/$t" -- -max_len=400000 >/dev/null 2>&1
done
du -sh corpus/*
