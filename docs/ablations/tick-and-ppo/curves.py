#!/usr/bin/env python3
"""The training scenes' goal rate per iteration (RG of log.csv, the stochastic policy; a 5-iteration running
mean) of several runs, as one SVG: curves.py OUT.svg LABEL=RUN/log.csv ..."""
import csv, sys

COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]
W, H, L, R, T, B = 720, 360, 60, 20, 20, 40


def series(path):
    rg = [float(r["RG"]) for r in csv.DictReader(open(path))]
    return [sum(rg[max(0, i - 4):i + 1]) / len(rg[max(0, i - 4):i + 1]) for i in range(len(rg))]


out, runs = sys.argv[1], [a.split("=", 1) for a in sys.argv[2:]]
data = [(label, series(path)) for label, path in runs]
n = max(len(s) for _, s in data)
x = lambda i: L + (W - L - R) * i / max(1, n - 1)
y = lambda v: H - B - (H - T - B) * v / 80.0
svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="11">',
       f'<rect width="{W}" height="{H}" fill="white"/>']
for v in range(0, 81, 20):
    svg.append(f'<line x1="{L}" y1="{y(v):.1f}" x2="{W - R}" y2="{y(v):.1f}" stroke="#ddd"/>'
               f'<text x="{L - 8}" y="{y(v) + 4:.1f}" text-anchor="end">{v}%</text>')
for i in range(0, n, 25):
    svg.append(f'<text x="{x(i):.1f}" y="{H - B + 16}" text-anchor="middle">{i}</text>')
svg.append(f'<text x="{(L + W - R) / 2}" y="{H - 6}" text-anchor="middle">iteration (training scenes, RG, 5-iteration mean)</text>')
for k, (label, s) in enumerate(data):
    c = COLOURS[k % len(COLOURS)]
    pts = " ".join(f"{x(i):.1f},{y(v):.1f}" for i, v in enumerate(s))
    svg.append(f'<polyline fill="none" stroke="{c}" stroke-width="1.5" points="{pts}"/>')
    svg.append(f'<text x="{x(n * 0.45):.1f}" y="{y(32) + 14 * k:.1f}" fill="{c}">{label}</text>')
svg.append("</svg>")
open(out, "w").write("\n".join(svg) + "\n")
