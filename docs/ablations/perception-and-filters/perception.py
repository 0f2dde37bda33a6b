#!/usr/bin/env python3
"""The runtime's people tracker against the emulated world's truth, over recordings of `rpl-tools sim --record`.

Usage: perception.py [--list] FILE.mcap... (--list: every ghost track, where, and the nearest person) (env RPL_TOOLS: the rpl-tools binary, default target/release/rpl-tools).
Per control period it matches the tracks of /people (odometry frame) to the truth's pedestrians and companion of
/sim/truth (world frame; the odometry-to-world transform is fitted to the robot's two paths), greedily within
0.5 m (the tracker's confirmed tracks, the companion's among them; not the UWB companion marker), and prints: people in the detector's view (4 m, +-120 deg) per period, the share of those without a
track (missed), tracks per period matching nobody (ghosts), and the median distance of a matched track from
its person.
"""
import json, math, os, subprocess, sys

TOOLS = os.environ.get("RPL_TOOLS", "target/release/rpl-tools")
PED, COMP = (0.23, 0.44, 0.83), (0.94, 0.63, 0.0)


def topic(path, name):
    out = subprocess.run([TOOLS, "mcap", "dump", path, name], capture_output=True, text=True, check=True).stdout
    return {j["log_time_ns"]: j["message"] for j in map(json.loads, out.splitlines())}


def close(c, rgb):
    return all(abs(c[k] - v) < 0.01 for k, v in zip("rgb", rgb))


def xy(c):
    return c["pose"]["position"]["x"], c["pose"]["position"]["y"]


def fit(pairs):
    """Rotation and translation taking odometry points to world points (least squares)."""
    n = len(pairs)
    ox = sum(p[0][0] for p in pairs) / n; oy = sum(p[0][1] for p in pairs) / n
    wx = sum(p[1][0] for p in pairs) / n; wy = sum(p[1][1] for p in pairs) / n
    s = sum((a[0] - ox) * (b[1] - wy) - (a[1] - oy) * (b[0] - wx) for a, b in pairs)
    c = sum((a[0] - ox) * (b[0] - wx) + (a[1] - oy) * (b[1] - wy) for a, b in pairs)
    th = math.atan2(s, c) if abs(s) + abs(c) > 1e-6 else 0.0
    ct, st = math.cos(th), math.sin(th)
    return th, (wx - (ct * ox - st * oy), wy - (st * ox + ct * oy))


def analyse(path, acc):
    truth, people, pose = topic(path, "/sim/truth"), topic(path, "/people"), topic(path, "/robot/pose")
    ticks = sorted(t for t in truth if t in pose)
    rows = []
    for t in ticks:
        e = truth[t]["entities"][0]["cylinders"]
        persons = [xy(c) for c in e if close(c["color"], PED) or close(c["color"], COMP)]
        robot = [xy(c) for c in e if not (close(c["color"], PED) or close(c["color"], COMP))][0]
        p = pose[t]["pose"]
        q = p["orientation"]
        rows.append((t, persons, robot, (p["position"]["x"], p["position"]["y"]), 2 * math.atan2(q["z"], q["w"])))
    th, (tx, ty) = fit([(r[3], r[2]) for r in rows])
    ct, st = math.cos(th), math.sin(th)
    world = lambda x, y: (ct * x - st * y + tx, st * x + ct * y + ty)
    prev = {}
    for t, persons, robot, _, heading in rows:
        tracks = []
        for en in people.get(t, {}).get("entities", []):
            if en["id"] == "people":
                tracks += [world(*xy(c)) for c in en["cylinders"] if not close(c["color"], COMP)]
        h = heading + th
        view = []
        for k, (x, y) in enumerate(persons):
            d = math.hypot(x - robot[0], y - robot[1])
            b = math.atan2(y - robot[1], x - robot[0]) - h
            b = math.atan2(math.sin(b), math.cos(b))
            view.append(d <= 4.0 and abs(b) <= 2 * math.pi / 3)
        pairs = sorted((math.dist(p, q), i, j) for i, p in enumerate(persons) for j, q in enumerate(tracks))
        used_p, used_t, match = set(), set(), {}
        for d, i, j in pairs:
            if d <= 0.5 and i not in used_p and j not in used_t:
                used_p.add(i); used_t.add(j); match[i] = j
                acc["errors"].append(d)
        acc["periods"] += 1
        acc["in_view"] += sum(view)
        acc["missed"] += sum(1 for i, v in enumerate(view) if v and i not in match)
        acc["ghosts"] += len(tracks) - len(used_t)
        if LIST:
            for j, (x, y) in enumerate(tracks):
                if j not in used_t:
                    near = min((math.dist((x, y), p) for p in persons), default=float("inf"))
                    print(f"{path} t={t/1e9:.1f} s robot ({robot[0]:.2f}, {robot[1]:.2f}): ghost ({x:.2f}, {y:.2f}), "
                          f"nearest person {near:.2f} m")
        acc["tracks"] += len(tracks)
    return acc


LIST = "--list" in sys.argv
files = [f for f in sys.argv[1:] if f != "--list"]
acc = dict(periods=0, in_view=0, missed=0, ghosts=0, tracks=0, errors=[])
for f in files:
    analyse(f, acc)
n = max(acc["periods"], 1)
print(f"{len(files)} recordings, {acc['periods']} periods: in view {acc['in_view']/n:.2f}/period, "
      f"missed {100*acc['missed']/max(acc['in_view'],1):.1f}%, tracks {acc['tracks']/n:.2f}/period, "
      f"ghosts {acc['ghosts']/n:.2f}/period ({100*acc['ghosts']/max(acc['tracks'],1):.1f}% of tracks), "
      f"matched tracks' position error median {sorted(acc['errors'])[len(acc['errors'])//2] if acc['errors'] else float('nan'):.3f} m")
