#!/usr/bin/env python3
"""The table of docs/shielded/many.sh's reports: per row, RG / HP with replayed and human-like people in SCN
(and solo where measured), D_com and LC. Usage: docs/shielded/many.py DIR NAME..."""
import json
import os
import sys


def main():
    d, names = sys.argv[1], sys.argv[2:]
    cells = [(k, m) for k in ("human", "replay") for m in ("scn", "solo")
             if any(os.path.exists(f"{d}/{n}-{k}-{m}.json") and os.path.getsize(f"{d}/{n}-{k}-{m}.json") for n in names)]
    print("| | " + " | ".join(f"{k} {m.upper() if m == 'scn' else m} RG / HP" for k, m in cells)
          + " | D_com human / replay (m) | LC human / replay (%) | trials per cell |")
    print("|---|" + "---|" * (len(cells) + 3))
    for n in names:
        c = {km: json.load(open(f"{d}/{n}-{km[0]}-{km[1]}.json")) for km in cells}
        print(f"| {n} | " + " | ".join(f"{c[km]['rg']:.1f} / {c[km]['hp']:.1f}" for km in cells)
              + f" | {c['human', 'scn']['d_com_m']:.2f} / {c['replay', 'scn']['d_com_m']:.2f}"
              + f" | {c['human', 'scn']['lc']:.1f} / {c['replay', 'scn']['lc']:.1f} | {c['human', 'scn']['trials']} |")


if __name__ == "__main__":
    main()
