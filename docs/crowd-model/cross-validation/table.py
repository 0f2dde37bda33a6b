#!/usr/bin/env python3
"""The leave-one-scene-out table of docs/crowd-model.md from cv.sh OUT (each fit's fit.json): per training scene left out, each rule's
ADE and KS of minimum distances there (profiles drawn), beside the published social force's, and each fold's ETH
row; then the means over the six folds. Usage: table.py OUT"""
import json
import os
import statistics
import sys

SCENES = ["hotel", "zara01", "zara02", "zara03", "students001", "students003"]
ALL_RULES = [("orca", "ORCA rule"), ("ttc", "time to collision"), ("sf", "social force, fitted"),
             ("ttc-speed", "time to collision, berth growing with speed")]
FITTED = "human-like, fitted (profiles drawn)"
PUBLISHED = "social force (Helbing & Molnár 1995)"


def rows(table):
    """A fit.json table (a list of rows): model -> (ADE, KS of minimum distances)."""
    return {r["model"]: (r["ade_m"], r["ks_min_distance"]) for r in table}


def main():
    out = sys.argv[1]
    # The rules whose six folds are in OUT (cv.sh's RULES may have run only some).
    RULES = [r for r in ALL_RULES if all(os.path.exists(f"{out}/{r[0]}-{s}/fit.json") for s in SCENES)]
    if not RULES:
        sys.exit(f"{out}: no rule with all six folds")
    first = RULES[0][0]
    held, eth = {}, {}
    for scene in SCENES:
        for rule, _ in RULES:
            fit = json.load(open(f"{out}/{rule}-{scene}/fit.json"))
            held[rule, scene] = rows(fit["held_out"]["rows"])
            eth[rule, scene] = rows(fit["eth"])[FITTED]
    print("| scene left out | published social force ADE / KS | "
          + " | ".join(f"{name} ADE / KS" for _, name in RULES)
          + " | ETH KS of the five-scene fits (" + ", ".join(r for r, _ in RULES) + ") |")
    print("|---|---|" + "---|" * len(RULES) + "---|")
    for scene in SCENES:
        pub = held[first, scene][PUBLISHED]
        cells = [f"{held[r, scene][FITTED][0]:.3f} / {held[r, scene][FITTED][1]:.3f}" for r, _ in RULES]
        print(f"| {scene} | {pub[0]:.3f} / {pub[1]:.3f} | " + " | ".join(cells) + " | "
              + " / ".join(f"{eth[r, scene][1]:.3f}" for r, _ in RULES) + " |")
    means = []
    for r, _ in RULES:
        ade = statistics.mean(held[r, s][FITTED][0] for s in SCENES)
        ks = statistics.mean(held[r, s][FITTED][1] for s in SCENES)
        means.append(f"{ade:.3f} / {ks:.3f} (objective {ade + ks:.4f})")
    pub_ade = statistics.mean(held[first, s][PUBLISHED][0] for s in SCENES)
    pub_ks = statistics.mean(held[first, s][PUBLISHED][1] for s in SCENES)
    print(f"| mean of the six | {pub_ade:.3f} / {pub_ks:.3f} (objective {pub_ade + pub_ks:.4f}) | " + " | ".join(means) + " | |")


if __name__ == "__main__":
    main()
