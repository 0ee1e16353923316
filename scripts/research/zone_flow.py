#!/usr/bin/env python3
"""Do drivers sweep a station's area in a direction that new routes could borrow? A flow
field from the history (each station's first FRACTION of routes by date, departure and
id): every driven zone step (centroid to centroid, first visits) is a unit vector at its
midpoint, and the flow at a point is their Gaussian-weighted mean (bandwidth BANDWIDTH m,
cut at 3 bandwidths). For each test route, the cosine between each driven step and the
flow at its midpoint: whether the route's sum is positive (the driven direction agrees with
the flow; reversing the route negates the sum), the mean per step, and the mean over the
steps that touch a zone the history never saw (where the transition counts say nothing).

Standard library only.

  python3 scripts/research/zone_flow.py ROUTE_DATA ACTUAL_SEQUENCES BANDWIDTH STATION...
"""
import collections
import json
import math
import sys

from lmrrc import centroids, split, zone_order


def plane(origin):
    scale = math.cos(math.radians(origin[0]))
    return lambda c: ((c[1] - origin[1]) * 111320 * scale, (c[0] - origin[0]) * 110540)


def steps(order, xy, c):
    for a, b in zip(order, order[1:]):
        (ax, ay), (bx, by) = xy(c[a]), xy(c[b])
        dx, dy = bx - ax, by - ay
        n = math.hypot(dx, dy)
        if n >= 1:
            yield a, b, ((ax + bx) / 2, (ay + by) / 2), (dx / n, dy / n)


def main():
    routes = json.load(open(sys.argv[1]))
    actual = json.load(open(sys.argv[2]))
    bandwidth = float(sys.argv[3])
    cell = 3 * bandwidth
    print("| station | test routes | driven direction agrees with the flow | mean step cosine | steps touching a new zone | their mean cosine |")
    print("| --- | --- | --- | --- | --- | --- |")
    for station in sys.argv[4:]:
        history, test = split(routes, station, 0.8, actual)
        first = routes[history[0]]["stops"]
        depot = next(s for s in first.values() if s["type"] == "Station")
        xy = plane((depot["lat"], depot["lng"]))
        grid = collections.defaultdict(list)
        seen = set()
        for r in history:
            order = zone_order(routes[r]["stops"], actual[r]["actual"])
            seen.update(order)
            for _, _, p, v in steps(order, xy, centroids(routes[r]["stops"])):
                grid[int(p[0] // cell), int(p[1] // cell)].append((p, v))

        def flow(p):
            fx = fy = w = 0.0
            gx, gy = int(p[0] // cell), int(p[1] // cell)
            for i in (gx - 1, gx, gx + 1):
                for j in (gy - 1, gy, gy + 1):
                    for q, v in grid.get((i, j), ()):
                        d2 = (q[0] - p[0]) ** 2 + (q[1] - p[1]) ** 2
                        if d2 <= cell * cell:
                            k = math.exp(-d2 / (2 * bandwidth * bandwidth))
                            fx, fy, w = fx + k * v[0], fy + k * v[1], w + k
            return (fx / w, fy / w) if w > 0 else (0.0, 0.0)

        agree = total = new = 0
        cos_all = cos_new = 0.0
        for r in test:
            order = zone_order(routes[r]["stops"], actual[r]["actual"])
            route_sum = 0.0
            for a, b, p, v in steps(order, xy, centroids(routes[r]["stops"])):
                f = flow(p)
                cos = v[0] * f[0] + v[1] * f[1]
                route_sum += cos
                cos_all += cos
                total += 1
                if a not in seen or b not in seen:
                    new += 1
                    cos_new += cos
            agree += route_sum > 0
        print(f"| {station} | {len(test)} | {agree} ({agree / len(test):.2f}) | "
              f"{cos_all / max(total, 1):.3f} | {new} | {cos_new / max(new, 1):.3f} |")


if __name__ == "__main__":
    main()
