#!/usr/bin/env python3
"""Picks the policy to ship among runs, on the training scenes only (held-out ETH stays a test set): the
deterministic policy, 300 trials per scene, mode and kind of pedestrians, seed 0; the score is the mean RG
over the 24 cells minus the mean HP. Usage: docs/ablations/choose.py DATA RUN... (needs target/release/rpl-train)."""
import json, subprocess, sys

SCENES = ["hotel", "zara01", "zara02", "zara03", "students001", "students003"]


def score(data, planner_args, trials="300"):
    """Mean RG and mean HP over the 24 training cells of `rpl-train eval` with `planner_args`."""
    rg, hp = [], []
    for s in SCENES:
        for mode in ("scn", "solo"):
            for crowd in ("replay", "reactive"):
                out = subprocess.run(["target/release/rpl-train", "eval", "--data", data, "--scene", s, "--mode", mode,
                                      "--pedestrians", crowd, "--trials", trials, "--seed", "0", "--json"] + planner_args,
                                     capture_output=True, text=True, check=True).stdout
                e = json.loads(out)
                rg.append(e["rg"]); hp.append(e["hp"])
    return sum(rg) / len(rg), sum(hp) / len(hp)


if __name__ == "__main__":
    data, runs = sys.argv[1], sys.argv[2:]
    for run in runs:
        rg, hp = score(data, ["--planner", "policy", "--policy", f"{run}/policy.rplw"])
        print(f"| {run} | {rg:.1f} | {hp:.1f} | {rg - hp:.1f} |")
