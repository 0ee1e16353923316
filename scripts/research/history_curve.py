#!/usr/bin/env python3
"""Draws the stop score against days of history as an SVG line chart.

Reads the JSON that `routelore evaluate --default-only --history-days D1,D2,... --json F`
writes (one entry per D: its training routes and the means per group) and writes an SVG
with one line per group (`all` and each station), days on a log axis. Standard library only.

    python3 scripts/research/history_curve.py F docs/history-days.svg
"""

import json
import math
import sys

WIDTH, HEIGHT = 640, 380
LEFT, RIGHT, TOP, BOTTOM = 70, 150, 30, 50
COLOURS = ["#222222", "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"]


def main(source, target):
    with open(source) as f:
        curve = json.load(f)["history_days"]
    days = [c["days"] for c in curve]
    groups = sorted({g for c in curve for g in c["means"]}, key=lambda g: (g != "all", g))
    series = {
        g: [(c["days"], c["means"][g]["stop"]) for c in curve if g in c["means"]]
        for g in groups
    }
    scores = [s for points in series.values() for _, s in points]
    lo, hi = 0.0, max(scores) * 1.1
    x0, x1 = math.log(min(days)), math.log(max(days))
    span = (x1 - x0) or 1.0

    def x(d):
        return LEFT + (math.log(d) - x0) / span * (WIDTH - LEFT - RIGHT)

    def y(s):
        return TOP + (hi - s) / (hi - lo) * (HEIGHT - TOP - BOTTOM)

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" '
        f'viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">',
        f'<rect width="{WIDTH}" height="{HEIGHT}" fill="white"/>',
        f'<text x="{LEFT}" y="18" font-size="14">Stop score (lower is closer to the drivers) '
        "against days of history</text>",
    ]
    bottom, right = HEIGHT - BOTTOM, WIDTH - RIGHT
    out.append(f'<line x1="{LEFT}" y1="{bottom}" x2="{right}" y2="{bottom}" stroke="black"/>')
    out.append(f'<line x1="{LEFT}" y1="{TOP}" x2="{LEFT}" y2="{bottom}" stroke="black"/>')
    for d in days:
        out.append(f'<line x1="{x(d):.1f}" y1="{bottom}" x2="{x(d):.1f}" y2="{bottom + 5}" stroke="black"/>')
        out.append(f'<text x="{x(d):.1f}" y="{bottom + 18}" text-anchor="middle">{d}</text>')
    out.append(
        f'<text x="{(LEFT + right) / 2:.1f}" y="{HEIGHT - 10}" text-anchor="middle">'
        "days of history before the test period (log scale)</text>"
    )
    ticks = 5
    for k in range(ticks + 1):
        s = lo + (hi - lo) * k / ticks
        out.append(f'<line x1="{LEFT - 5}" y1="{y(s):.1f}" x2="{LEFT}" y2="{y(s):.1f}" stroke="black"/>')
        out.append(f'<text x="{LEFT - 8}" y="{y(s) + 4:.1f}" text-anchor="end">{s:.3f}</text>')
    for i, g in enumerate(groups):
        colour = COLOURS[i % len(COLOURS)]
        points = " ".join(f"{x(d):.1f},{y(s):.1f}" for d, s in series[g])
        width = 3 if g == "all" else 1.5
        out.append(f'<polyline points="{points}" fill="none" stroke="{colour}" stroke-width="{width}"/>')
        for d, s in series[g]:
            out.append(f'<circle cx="{x(d):.1f}" cy="{y(s):.1f}" r="3" fill="{colour}"/>')
        ly = TOP + 20 + 18 * i
        out.append(f'<line x1="{right + 15}" y1="{ly}" x2="{right + 35}" y2="{ly}" stroke="{colour}" stroke-width="{width}"/>')
        out.append(f'<text x="{right + 40}" y="{ly + 4}">{g}</text>')
    out.append("</svg>")
    with open(target, "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
