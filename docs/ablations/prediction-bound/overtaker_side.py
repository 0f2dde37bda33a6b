#!/usr/bin/env python3
"""Which side the hits from behind pass on: for each `rpl-train sim --json` run, the pedestrian hits from behind
(bearing beyond ±90°) counted by the hitter's side of the robot and of the companion (the companion's side: the
hitter's lateral offset in the robot's frame minus the companion's, positive to the left).

usage: overtaker_side.py FILE.jsonl [FILE.jsonl ...]
"""
import json, math, sys
for p in sys.argv[1:]:
    eps=[json.loads(l) for l in open(p) if l.strip()]
    hb=[e["hit"] for e in eps if e.get("hit") and abs(e["hit"]["bearing"])>math.pi/2]
    lat=[h["distance"]*math.sin(h["bearing"]) for h in hb]
    left=sum(1 for y in lat if y>0); right=len(lat)-left
    # relative to companion line
    rc=[h["distance"]*math.sin(h["bearing"]) - h["companion"][0]*math.sin(h["companion"][1]) for h in hb if h.get("companion")]
    lc=sum(1 for y in rc if y>0)
    print(f"{p}: n={len(eps)} behind={len(hb)} robot-left={left} right={right}  companion-line left={lc} right={len(rc)-lc}")
