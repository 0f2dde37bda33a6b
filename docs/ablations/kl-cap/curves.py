#!/usr/bin/env python3
"""Training-scene RG and HP (stochastic policy, % of episodes; 25-iteration running mean) per iteration of runs, as
one SVG: curves.py OUT.svg LABEL=RUN/log.csv ...  (docs/ablations.md, 2026-12-16)."""
import csv, sys

out, runs = sys.argv[1], [a.split("=", 1) for a in sys.argv[2:]]
W, H, L, B = 720, 360, 60, 40
colors = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"]
series = []
for label, path in runs:
    rows = list(csv.DictReader(open(path)))
    for key, dash in (("RG", ""), ("HP", "6,4")):
        v = [float(r[key]) for r in rows]
        smooth = [sum(v[max(0, i - 24):i + 1]) / len(v[max(0, i - 24):i + 1]) for i in range(len(v))]
        series.append((f"{label} {key}", smooth, dash))
n = max(len(s[1]) for s in series)
x = lambda i: L + (W - L - 20) * i / max(1, n - 1)
y = lambda p: H - B - (H - B - 20) * p / 80.0
svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="11">',
       f'<rect width="{W}" height="{H}" fill="white"/>']
for p in range(0, 81, 20):
    svg.append(f'<line x1="{L}" y1="{y(p)}" x2="{W-20}" y2="{y(p)}" stroke="#ddd"/><text x="{L-8}" y="{y(p)+4}" text-anchor="end">{p}%</text>')
for i in range(0, n, max(1, n // 6 // 50 * 50 or 50)):
    svg.append(f'<text x="{x(i)}" y="{H-B+16}" text-anchor="middle">{i}</text>')
svg.append(f'<text x="{(L+W)/2}" y="{H-6}" text-anchor="middle">iteration</text>')
svg.append(f'<text x="{L}" y="14">training scenes, stochastic policy: RG (solid) and HP (dashed), 25-iteration mean</text>')
for k, (label, v, dash) in enumerate(series):
    c = colors[(k // 2) % len(colors)]
    pts = " ".join(f"{x(i):.1f},{y(p):.1f}" for i, p in enumerate(v))
    svg.append(f'<polyline fill="none" stroke="{c}" stroke-width="1.5" stroke-dasharray="{dash}" points="{pts}"/>')
    if not dash:
        svg.append(f'<text x="{W-25}" y="{y(v[-1])-4}" text-anchor="end" fill="{c}">{label.rsplit(" ", 1)[0]}</text>')
svg.append("</svg>")
open(out, "w").write("\n".join(svg))
