#!/usr/bin/env python3
"""Do drivers have a turning habit? Over every route of a station, in the driven sequence
(the station at both ends, stops at the same place skipped): the share of right turns among
consecutive stop triples, the same among triples inside one zone, the share of zone runs of
at least three stops that go round clockwise (signed area of the run's stops in driven
order), and the share of whole routes that go round clockwise (the closed stop sequence).
A habit would show as shares away from one half. Standard library only.

  python3 scripts/research/zone_turns.py ROUTE_DATA ACTUAL_SEQUENCES STATION...
"""
import json
import math
import sys


def plane(points):
    """Local east/north metres around the first point (flat within a route)."""
    lat0 = math.radians(points[0][0])
    return [(math.radians(p[1]) * math.cos(lat0) * 6371000, math.radians(p[0]) * 6371000)
            for p in points]


def cross(a, b, c):
    return (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])


def area(points):
    """Twice the signed area; negative is clockwise."""
    return sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(points, points[1:] + points[:1]))


def share(hits, total):
    return f"{hits / total:.3f} ({total})" if total else "-"


def main():
    routes = json.load(open(sys.argv[1]))
    actual = json.load(open(sys.argv[2]))
    print("| station | right turns | right turns inside a zone | zone runs clockwise | routes clockwise |")
    print("| --- | --- | --- | --- | --- |")
    for station in sys.argv[3:]:
        right = turns = zright = zturns = zcw = zruns = rcw = n_routes = 0
        for r in sorted(r for r in routes if routes[r]["station_code"] == station):
            stops = routes[r]["stops"]
            order = sorted(actual[r]["actual"], key=actual[r]["actual"].get)
            order.append(order[0])
            points, zones = [], []
            for s in order:
                p = (stops[s]["lat"], stops[s]["lng"])
                if points and p == points[-1]:
                    continue
                points.append(p)
                zones.append(stops[s].get("zone_id") if stops[s]["type"] != "Station" else None)
            xy = plane(points)
            for i in range(len(xy) - 2):
                c = cross(xy[i], xy[i + 1], xy[i + 2])
                if c == 0:
                    continue
                turns += 1
                right += c < 0
                if zones[i] and zones[i] == zones[i + 1] == zones[i + 2]:
                    zturns += 1
                    zright += c < 0
            start = 0
            for i in range(1, len(xy) + 1):
                if i == len(xy) or zones[i] != zones[start]:
                    if zones[start] and i - start >= 3:
                        a = area(xy[start:i])
                        if a:
                            zruns += 1
                            zcw += a < 0
                    start = i
            n_routes += 1
            rcw += area(xy[:-1]) < 0
        print(f"| {station} | {share(right, turns)} | {share(zright, zturns)} | "
              f"{share(zcw, zruns)} | {share(rcw, n_routes)} |")


if __name__ == "__main__":
    main()
