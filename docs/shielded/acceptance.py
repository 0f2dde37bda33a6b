#!/usr/bin/env python3
"""The acceptance table from docs/shielded/acceptance.sh's reports: per row, RG / HP of every world and mode,
D_com and LC in SCN. The candidate's rows from DIR, the others from BASELINES (default DIR): a later candidate's
reports beside the same seed's baseline rows. Usage: docs/shielded/acceptance.py DIR [BASELINES]"""
import json
import os
import sys

ROWS = [("candidate", "candidate behind both filters"), ("shipped", "shipped network of the time (distil-seed0 before 2026-12-24, then companion-seed0, then companion-solo-seed0) behind both filters"),
        ("straight-orca-search", "straight behind both filters"),
        ("orca-search-robot", "ORCA, robot's sensor, behind the search filter"), ("orca-robot", "ORCA, robot's sensor")]


def main():
    d = sys.argv[1]
    base = sys.argv[2] if len(sys.argv) > 2 else d
    print("| | human SCN | human solo | replay SCN | replay solo | reactive SCN | reactive solo |"
          " D_com human / replay / reactive (m) | LC human / replay (%) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, label in ROWS:
        c = {(k, m): json.load(open(f"{d if name == 'candidate' else base}/{name}-{k}-{m}.json"))
             for k in ("human", "replay", "reactive") for m in ("scn", "solo")}
        rh = lambda k, m: f"{c[k, m]['rg']:.1f} / {c[k, m]['hp']:.1f}"
        dc = lambda k: f"{c[k, 'scn']['d_com_m']:.2f}"
        print(f"| {label} | " + " | ".join(rh(k, m) for k in ("human", "replay", "reactive") for m in ("scn", "solo"))
              + f" | {dc('human')} / {dc('replay')} / {dc('reactive')} | {c['human', 'scn']['lc']:.1f} / {c['replay', 'scn']['lc']:.1f} |")
    cor = [f"{d}/candidate-corridor-{m}.json" for m in ("scn", "solo")]
    if all(os.path.exists(p) for p in cor):
        s, o = (json.load(open(p)) for p in cor)
        print(f"\ncandidate in the corridor, SCN / solo RG: {s['rg']:.1f} / {o['rg']:.1f}")


if __name__ == "__main__":
    main()
