#!/usr/bin/env python3
"""Prints docs/results.md's ETH table rows from the JSON reports of docs/baselines/eth.sh: OUT CROWD MODE.
The decision-time column is left out (docs/results.md's comes from separate single-thread runs)."""
import json, sys

out, crowd, mode = sys.argv[1:4]
rows = [("straight", "straight (floor)"), ("orca", "ORCA, all around (the paper's)"),
        ("orca-robot", "ORCA, robot's sensor"), ("search-true-future", "search, true future (ceiling)"),
        ("search-cv-all", "search, constant velocity, all around"),
        ("search-cv-view", "search, constant velocity, robot's view"),
        ("search-standing-view", "search, people standing, robot's view"), ("policy", "policy paper-seed0"),
        ("policy-orca", "the built-in policy behind its shield (distil-seed0 before 2026-12-24)"),
        ("policy-search", "research: the built-in policy behind the search (distil-seed0 before 2026-12-24)")]
for key, label in rows:
    try:
        e = json.load(open(f"{out}/{crowd}-{mode}-{key}.json"))
    except FileNotFoundError:
        continue
    d = lambda k: "-" if e.get(k) is None else f"{e[k]:.2f}"
    cells = [label] + [f"{e[k]:.1f}" for k in ("rg", "lc", "hc", "hp", "hp_from_behind", "hp_from_outside_view", "ho", "timeout")]
    cells += [f"{e['mean_time_to_goal_s']:.1f}", d("d_ped_m"), d("d_com_m")]
    print("| " + " | ".join(cells) + " |")
