#!/usr/bin/env python3
"""Summarise the pedestrian hits of `rpl-train sim --json` runs (the "hit" object of each HP episode).

usage: hits.py FILE.jsonl [FILE.jsonl ...]
"""
import json, math, sys, statistics as st

def summary(path):
    eps = [json.loads(l) for l in open(path) if l.strip()]
    hits = [e["hit"] for e in eps if e.get("hit")]
    n = len(eps)
    def pct(f):
        return 100.0 * sum(1 for h in hits if f(h)) / n
    behind = lambda h: abs(h["bearing"]) > math.pi / 2
    same_way = lambda h: abs(h["pedestrian_heading"]) < math.pi / 3
    slow = lambda h: h["robot_speed_last_second"] < 0.35
    never = lambda h: h["steps_unseen"] is None
    print(f"{path}: {n} episodes, HP {100.0 * len(hits) / n:.1f}")
    print(f"  from behind {pct(behind):.1f}; of those walking the robot's way (|heading| < 60°) {pct(lambda h: behind(h) and same_way(h)):.1f},"
          f" never seen {pct(lambda h: behind(h) and never(h)):.1f}")
    print(f"  robot slow (< 0.35 m/s over the last second) at a hit from behind {pct(lambda h: behind(h) and slow(h)):.1f}, from the front {pct(lambda h: not behind(h) and slow(h)):.1f}")
    if hits:
        b = [h for h in hits if behind(h)]
        if b:
            print(f"  hits from behind: pedestrian speed median {st.median(h['pedestrian_speed'] for h in b):.2f} m/s,"
                  f" robot speed over the last second median {st.median(h['robot_speed_last_second'] for h in b):.2f} m/s")
            c = [h["companion"] for h in b if h.get("companion")]
            if c:
                side = [d * math.sin(phi) for d, phi in c]
                ahead = [d * math.cos(phi) for d, phi in c]
                print(f"  companion at hits from behind: median {st.median(d for d, _ in c):.2f} m away,"
                      f" ahead {st.median(ahead):+.2f} m, left {st.median(side):+.2f} m")

for p in sys.argv[1:]:
    summary(p)
