#!/usr/bin/env python3
"""Prints docs/ablations.md's table row of a run made by docs/ablations/run.sh: RUN [LABEL]. The corridor cells
are evaluated here (300 trials per mode, seed 0; needs target/release/rpl-train)."""
import csv, json, subprocess, sys

run = sys.argv[1]
label = sys.argv[2] if len(sys.argv) > 2 else run
rows = list(csv.DictReader(open(f"{run}/log.csv")))
last = rows[-20:]
mean = lambda k: sum(float(r[k]) for r in last) / len(last)
seconds = sum(float(r["seconds"]) for r in rows)
seed = json.load(open(f"{run}/config.json"))["seed"]
cells = [label, str(seed), f"{seconds:.0f} s", f"{mean('avg_discounted_return'):,.0f}",
         " / ".join(f"{mean(k):.1f}" for k in ("RG", "HP", "LC", "TO"))]
for crowd in ("replay", "reactive"):
    for mode in ("scn", "solo"):
        e = json.load(open(f"{run}/eth-{crowd}-{mode}.json"))
        cells.append(f"{e['rg']:.1f} / {e['hp']:.1f} / {e['timeout']:.1f}")
for mode in ("scn", "solo"):
    out = subprocess.run(["target/release/rpl-train", "eval", "--scene", "corridor", "--planner", "policy", "--policy",
                          f"{run}/policy.rplw", "--mode", mode, "--trials", "300", "--seed", "0", "--json"],
                         capture_output=True, text=True, check=True).stdout
    e = json.loads(out)
    cells.append(f"{e['rg']:.1f} / {e['hp']:.1f}")
print("| " + " | ".join(cells) + " |")
