#!/usr/bin/env python3
"""The six acceptance cells of evaluation directories made by cells.sh: RG / HP / LC (HP from behind, HO, TO)."""
import json, sys, os
for d in sys.argv[1:]:
    cells = []
    for f in ("eth-replay-scn", "eth-replay-solo", "eth-reactive-scn", "eth-reactive-solo", "corridor-scn", "corridor-solo"):
        p = os.path.join(d, f + ".json")
        if not os.path.exists(p):
            cells.append("-"); continue
        r = json.load(open(p))
        cells.append(f"{r['rg']:.1f} / {r['hp']:.1f} / {r['lc']:.1f} ({r['hp_from_behind']:.1f}, HO {r['ho']:.1f}, TO {r['timeout']:.1f})")
    print(f"| {os.path.basename(d.rstrip('/'))} | " + " | ".join(cells) + " |")
