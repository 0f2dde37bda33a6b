#!/usr/bin/env python3
"""The rows of docs/shielded.md from docs/shielded/cells.sh's reports: per planner, each cell's RG / HP, then in
SCN D_com and the companionship shares. Usage: docs/shielded/table.py DIR NAME..."""
import json
import sys


def cell(d, name, crowd, mode):
    return json.load(open(f"{d}/{name}-{crowd}-{mode}.json"))


def main():
    d, names = sys.argv[1], sys.argv[2:]
    print("| | human SCN RG / HP | human solo RG / HP | replay SCN RG / HP | replay solo RG / HP |"
          " D_com human / replay (m) | in company / beside / behind, human SCN (%) | LC human / replay |")
    print("|---|---|---|---|---|---|---|---|")
    for n in names:
        c = {(k, m): cell(d, n, k, m) for k in ("human", "replay") for m in ("scn", "solo")}
        rh = lambda k, m: f"{c[k, m]['rg']:.1f} / {c[k, m]['hp']:.1f}"
        h = c["human", "scn"]
        print(f"| {n} | {rh('human', 'scn')} | {rh('human', 'solo')} | {rh('replay', 'scn')} | {rh('replay', 'solo')} |"
              f" {h['d_com_m']:.2f} / {c['replay', 'scn']['d_com_m']:.2f} |"
              f" {h['company_pct']:.1f} / {h['beside_pct']:.1f} / {h['behind_pct']:.1f} |"
              f" {h['lc']:.1f} / {c['replay', 'scn']['lc']:.1f} |")


if __name__ == "__main__":
    main()
