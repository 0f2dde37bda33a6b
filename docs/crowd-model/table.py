#!/usr/bin/env python3
"""docs/results.md's tables of the human-like world from docs/crowd-model/eth.sh OUT: the planners' rows per mode,
then how RG / HP move with each variant of a choice the data cannot settle. Usage: table.py OUT"""
import json, os, sys

out = sys.argv[1]
ROWS = [
    ("straight", "straight (floor)"),
    ("orca", "ORCA, all around (the paper's)"),
    ("orca-robot", "ORCA, robot's sensor"),
    ("search-true-future", "search, true future (ceiling)"),
    ("search-true-future-view", "search, true future of the people in view"),
    ("search-cv-all", "search, constant velocity, all around"),
    ("search-cv-view", "search, constant velocity, robot's view"),
    ("search-standing-view", "search, people standing, robot's view"),
    ("straight-orca-search", "the filters alone: straight behind both (`straight-orca-search`)"),
    ("orca-robot-search", "ORCA, robot's sensor, behind the search (`orca-search --orca-sensing robot`)"),
    ("policy-orca-search", "shipped: the built-in policy (companion-solo-seed0; before it companion-seed0) behind both filters (`policy-orca-search`)"),
]


def load(name):
    path = os.path.join(out, name + ".json")
    if not os.path.exists(path) or os.path.getsize(path) == 0:  # not run, or still running
        return None
    return json.load(open(path))


def f(x, nd=1):
    return "-" if x is None else f"{x:.{nd}f}"


for mode in ("scn", "solo"):
    print(f"\n{mode.upper() if mode == 'scn' else 'Solo'}:\n")
    print("| | RG | LC | HC | HP | HP from behind | HP unseen | HO | TO | time to goal (s) | D_ped (m) | D_com (m) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for key, label in ROWS:
        r = load(f"human-{key}-{mode}")
        if r is None:
            continue
        print(f"| {label} | {f(r['rg'])} | {f(r['lc'])} | {f(r['hc'])} | {f(r['hp'])} | {f(r['hp_from_behind'])} | "
              f"{f(r['hp_from_outside_view'])} | {f(r['ho'])} | {f(r['timeout'])} | {f(r['mean_time_to_goal_s'])} | "
              f"{f(r['d_ped_m'], 2)} | {f(r['d_com_m'], 2)} |")

variants = sorted({n[: n.index("-straight-")] for n in os.listdir(out) if "-straight-" in n and not n.startswith("human-")},
                  key=lambda v: (v.rsplit("-", 1)[0], float(v.rsplit("-", 1)[1])))
print("\nRG / HP (SCN; solo) as a choice the data cannot settle moves:\n")
print("| world | straight | ORCA, all around | shipped |")
print("|---|---|---|---|")
for v in ["fitted"] + variants:
    cells = []
    for planner in ("straight", "orca", "policy-orca-search"):
        name = "human-" + planner if v == "fitted" else f"{v}-{planner}"
        a, b = load(name + "-scn"), load(name + "-solo")
        cells.append("-" if a is None or b is None else f"{a['rg']:.1f} / {a['hp']:.1f}; {b['rg']:.1f} / {b['hp']:.1f}")
    print(f"| {v} | " + " | ".join(cells) + " |")
