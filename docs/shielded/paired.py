#!/usr/bin/env python3
"""The RG difference between two planners on the same trials, with a paired bootstrap interval.

    docs/shielded/paired.py A.json B.json [RESAMPLES]

A.json, B.json: `rpl-train eval ... --json` reports of the same scene, mode, crowd, seed and trials (with their
per-trial lists). Prints A's and B's RG, their difference (A - B, points) and its 95% interval over trials
resampled with replacement (the same trials for both, so that what the trials share cancels), and how often
each reached the goal where the other did not. The resampling is seeded: the same input gives the same figures.
"""
import json
import random
import sys


def outcomes(path):
    d = json.load(open(path))
    return d, {t["trial"]: t["outcome"] == "RG" for t in d["per_trial"]}


def main():
    (da, a), (db, b) = outcomes(sys.argv[1]), outcomes(sys.argv[2])
    resamples = int(sys.argv[3]) if len(sys.argv) > 3 else 10000
    for k in ("scene", "mode", "pedestrians", "seed", "trials"):
        if da[k] != db[k]:
            sys.exit(f"the two reports differ in {k}: {da[k]} against {db[k]}")
    trials = sorted(a)
    if trials != sorted(b):
        sys.exit("the two reports are not of the same trials")
    diff = [int(a[t]) - int(b[t]) for t in trials]
    n = len(diff)
    rng = random.Random(0)
    boot = sorted(sum(diff[rng.randrange(n)] for _ in range(n)) * 100.0 / n for _ in range(resamples))
    lo, hi = boot[int(0.025 * resamples)], boot[int(0.975 * resamples) - 1]
    only_a = sum(1 for x in diff if x > 0)
    only_b = sum(1 for x in diff if x < 0)
    print(f"{n} trials ({da['scene']} {da['mode']}, {da['pedestrians']}, seed {da['seed']})")
    print(f"A {da['planner']}: RG {100.0 * sum(a.values()) / n:.1f}; B {db['planner']}: RG {100.0 * sum(b.values()) / n:.1f}")
    print(f"A - B: {100.0 * sum(diff) / n:+.1f} points, 95% paired bootstrap interval {lo:+.1f} to {hi:+.1f}")
    print(f"trials A reached and B did not: {only_a}; B reached and A did not: {only_b}")


if __name__ == "__main__":
    main()
