#!/usr/bin/env python3
"""docs/shielded.md's table of the human-like cells over several evaluation seeds, from docs/shielded/cells.sh's
reports (CROWDS=human) in DIR/seed-S/: per planner and seed, SCN and solo RG / HP, SCN D_com and LC.
Usage: docs/shielded/human_table.py DIR SEED,SEED,... NAME..."""
import json
import sys


def main():
    d, seeds, names = sys.argv[1], sys.argv[2].split(","), sys.argv[3:]
    head = " | ".join(f"seed {s}: SCN RG / HP | solo RG / HP | D_com (m) / LC (%)" for s in seeds)
    print(f"| | {head} |")
    print("|---|" + "---|---|---|" * len(seeds))
    for n in names:
        cells = []
        for s in seeds:
            scn, solo = (json.load(open(f"{d}/seed-{s}/{n}-human-{m}.json")) for m in ("scn", "solo"))
            cells.append(f"{scn['rg']:.1f} / {scn['hp']:.1f} | {solo['rg']:.1f} / {solo['hp']:.1f} |"
                         f" {scn['d_com_m']:.2f} / {scn['lc']:.1f}")
        print(f"| {n} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
