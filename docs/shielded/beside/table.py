#!/usr/bin/env python3
"""Tables docs/shielded/beside/sweep.sh's OUT: per row the mean over the seeds of RG, HP, LC, hits from behind, D_com."""
import collections, glob, json, sys

rows = collections.defaultdict(list)
for f in sorted(glob.glob(sys.argv[1] + "/*.json")):
    text = open(f).read().strip()
    if text:
        rows[f.split("/")[-1].rsplit("-s", 1)[0]].append(json.loads(text))
print("| row | seeds | RG | HP | LC | HP from behind | D_com (m) | beside (% of time) |")
print("|---|---|---|---|---|---|---|---|")
for name in sorted(rows, key=lambda n: (not n.startswith("beside"), n)):
    r = rows[name]
    m = lambda k: sum(x[k] for x in r) / len(r)
    print(f"| {name} | {len(r)} | {m('rg'):.1f} | {m('hp'):.1f} | {m('lc'):.1f} | {m('hp_from_behind'):.1f} | {m('d_com_m'):.2f} | {m('beside_pct'):.1f} |")
