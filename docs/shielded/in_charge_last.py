#!/usr/bin/env python3
"""Who set the robot's command in the last 1 s and 3 s of each episode, by how the episode ended: the episodes
recorded by docs/shielded/in_charge.sh OUT (its in_charge.txt and eth-MODE-K.mcap files).
Usage: docs/shielded/in_charge_last.py OUT [RPL_TOOLS_BINARY]"""
import collections
import json
import subprocess
import sys

out = sys.argv[1]
tools = sys.argv[2] if len(sys.argv) > 2 else "target/release/rpl-tools"
ends = {}
for line in open(f"{out}/in_charge.txt"):
    mode, k, end, *_ = line.split()
    ends[(mode, int(k))] = end
for mode in ["scn", "solo"]:
    shares = collections.defaultdict(collections.Counter)
    for (m, k), end in sorted(ends.items()):
        if m != mode:
            continue
        dump = subprocess.run([tools, "mcap", "dump", f"{out}/eth-{m}-{k}.mcap", "/action"],
                              capture_output=True, text=True, check=True).stdout
        who = [json.loads(l)["message"]["in_charge"] for l in dump.splitlines() if l.strip()]
        for periods in (10, 30):
            shares[(end, periods)].update(who[-periods:])
    for (end, periods), c in sorted(shares.items()):
        n = sum(c.values())
        print(mode, end, f"last {periods // 10} s:", ", ".join(f"{x} {100 * v / n:.0f}%" for x, v in c.most_common()))
