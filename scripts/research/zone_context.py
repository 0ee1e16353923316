#!/usr/bin/env python3
"""What a station's history says about a test route's next zone, on the chronological
split (each station's first FRACTION of routes by date, departure and id is the history,
the rest the test routes; zones in first-visit order):

- context: at each step of a driven test zone order, the remaining zone most often driven
  next after the current one in the history (first order), against the one most often
  driven after the previous and the current zone (second order), on the steps where both
  have counts: does a longer context predict the next zone better?
- new zones: the share of each test route's zones the history never saw, and how far each
  such zone's centroid is from the nearest zone of the history, beside the spacing of the
  history's own zones (median nearest-neighbour distance): renamed zones would sit on top
  of old ones.

Standard library only; `lmrrc.py` beside it supplies the split and the zone orders. Its
split is routelore's (`learn::split_routes`, `--split chronological:FRACTION`) to the
route: on DLA3, DSE2 and DBO1 at the default 0.8 (and at 0.7) the test routes are exactly
the ones `routelore evaluate` scores (DLA3 51, DSE2 25, DBO1 12 at 0.8; checked on
2026-12-25, see `lmrrc.py`).

  python3 scripts/research/zone_context.py ROUTE_DATA ACTUAL_SEQUENCES [FRACTION] STATION...
"""
import collections
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lmrrc import centroids, fraction_and_stations, metres, split, top_share, zone_order  # noqa: E402


def context(orders, tests):
    first, second = collections.Counter(), collections.Counter()
    for order in orders:
        o = ["station"] + order + ["station"]
        for a, b in zip(o, o[1:]):
            first[a, b] += 1
        for a, b, c in zip(o, o[1:], o[2:]):
            second[a, b, c] += 1
    steps = both = hit1 = hit2 = 0.0
    for order in tests:
        o = ["station"] + order
        left = set(order)
        for i in range(1, len(o)):
            candidates = sorted(left)
            left.discard(o[i])
            if len(candidates) < 2:
                continue
            steps += 1
            s1 = {z: first[o[i - 1], z] for z in candidates}
            if i < 2 or max(s1.values()) == 0:
                continue
            s2 = {z: second[o[i - 2], o[i - 1], z] for z in candidates}
            if max(s2.values()) == 0:
                continue
            both += 1
            hit1 += top_share(s1, o[i])
            hit2 += top_share(s2, o[i])
    return steps, both, hit1 / max(both, 1), hit2 / max(both, 1)


def main():
    routes = json.load(open(sys.argv[1]))
    actual = json.load(open(sys.argv[2]))
    fraction, stations = fraction_and_stations(sys.argv[3:])
    print("| station | test steps | steps with both counts | next zone right, first order | second order | new zones per test route (mean share) | new zone to nearest history zone, median m | history zone spacing, median m |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for station in stations:
        history, test = split(routes, station, fraction, actual)
        order = lambda r: zone_order(routes[r]["stops"], actual[r]["actual"])
        steps, both, acc1, acc2 = context([order(r) for r in history], [order(r) for r in test])
        seen = {}
        for r in history:
            seen.update(centroids(routes[r]["stops"]))
        names = sorted(seen)
        spacing = sorted(min(metres(seen[z], seen[y]) for y in names if y != z) for z in names)
        shares, gaps = [], []
        for r in test:
            c = centroids(routes[r]["stops"])
            new = [z for z in c if z not in seen]
            shares.append(len(new) / max(len(c), 1))
            gaps += [min(metres(c[z], seen[y]) for y in names) for z in new]
        gaps.sort()
        median = lambda v: f"{v[len(v) // 2]:.0f}" if v else "-"
        print(f"| {station} | {steps:.0f} | {both:.0f} | {acc1:.3f} | {acc2:.3f} | "
              f"{sum(shares) / max(len(shares), 1):.3f} | {median(gaps)} | {median(spacing)} |")


if __name__ == "__main__":
    main()
