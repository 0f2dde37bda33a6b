#!/usr/bin/env python3
"""The shield's ORCA settings on the training scenes only (ETH stays a test set): for each setting, the shielded
shipped policy (`--planner policy-orca`) scored as docs/ablations/choose.py scores a policy (the 24 training
cells, TRIALS trials each, seed 0; mean RG minus mean HP).
Usage: docs/ablations/safety-filter/sweep_shield.py DATA TRIALS "ORCA OPTIONS"... (needs target/release/rpl-train)."""
import os, sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from choose import score  # noqa: E402

data, trials, settings = sys.argv[1], sys.argv[2], sys.argv[3:]
for setting in settings:
    rg, hp = score(data, ["--planner", "policy-orca"] + setting.split(), trials)
    print(f"| `{setting or 'defaults'}` | {rg:.1f} | {hp:.1f} | {rg - hp:.1f} |", flush=True)
