#!/usr/bin/env python3
"""docs/baselines.md's table of hits from behind on the six training scenes: straight, ORCA and the paper-seed0
policy, SCN and solo, replayed and reacting people, 300 trials per scene and mode, seed 0.
Usage: docs/baselines/training_scenes.py [DATA] (builds nothing: run `cargo build --release -p rpl-train` first)."""
import json, subprocess, sys

data = sys.argv[1] if len(sys.argv) > 1 else "../shared/datasets"
scenes = ["hotel", "zara01", "zara02", "zara03", "students001", "students003"]
planners = [("straight", ["--planner", "straight"]), ("ORCA (all around)", ["--planner", "orca"]),
            ("policy paper-seed0", ["--planner", "policy", "--policy", "core/policies/paper-seed0.rplw"])]
for mode in ("scn", "solo"):
    for label, args in planners:
        for crowd in ("replay", "reactive"):
            cells = []
            for s in scenes:
                out = subprocess.run(["target/release/rpl-train", "eval", "--data", data, "--scene", s, *args,
                                      "--mode", mode, "--pedestrians", crowd, "--trials", "300", "--seed", "0",
                                      "--json"], capture_output=True, text=True, check=True).stdout
                cells.append(json.loads(out))
            mean = lambda k: sum(c[k] for c in cells) / len(cells)
            row = [{"scn": "SCN", "solo": "solo"}[mode], label, crowd, f"{mean('rg'):.1f}", f"{mean('hp'):.1f}",
                   f"{mean('hp_from_behind'):.1f}"]
            row += [f"{c['rg']:.1f} / {c['hp']:.1f} / {c['hp_from_behind']:.1f}" for c in cells]
            print("| " + " | ".join(row) + " |")
