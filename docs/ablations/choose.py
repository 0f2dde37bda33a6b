#!/usr/bin/env python3
"""Picks the policy to ship among runs, on the training scenes only (held-out ETH stays a test set): the
deterministic policy, 300 trials per scene, mode and kind of pedestrians, seed 0; the score is the mean RG
over the 24 cells minus the mean HP. Usage: docs/ablations/choose.py DATA RUN... (needs target/release/rpl-train)."""
import json, subprocess, sys

data, runs = sys.argv[1], sys.argv[2:]
scenes = ["hotel", "zara01", "zara02", "zara03", "students001", "students003"]
for run in runs:
    rg, hp = [], []
    for s in scenes:
        for mode in ("scn", "solo"):
            for crowd in ("replay", "reactive"):
                out = subprocess.run(["target/release/rpl-train", "eval", "--data", data, "--scene", s,
                                      "--planner", "policy", "--policy", f"{run}/policy.rplw", "--mode", mode,
                                      "--pedestrians", crowd, "--trials", "300", "--seed", "0", "--json"],
                                     capture_output=True, text=True, check=True).stdout
                e = json.loads(out)
                rg.append(e["rg"]); hp.append(e["hp"])
    mean = lambda v: sum(v) / len(v)
    print(f"| {run} | {mean(rg):.1f} | {mean(hp):.1f} | {mean(rg) - mean(hp):.1f} |")
