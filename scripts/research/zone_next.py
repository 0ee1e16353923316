#!/usr/bin/env python3
"""Three ways a station's history might predict a test route's next zone better, each
against the plain transition counts, on the chronological split (each station's first
FRACTION of routes by date, departure and id is the history, the rest the test routes;
zones in first-visit order). At each step of a driven test zone order the candidates are
the zones still to visit; a predictor is right when it ranks the driven next zone first
(ties share the credit).

- availability: `N[a][b]` against `N[a][b] / (C[a][b] + k)`, where C counts the history
  routes that hold both zones (`C`) or hold b after a (`D`): does a pair that is rarely on
  the same route but adjacent whenever it is deserve more than its raw count?
- recency: counts weighted by `2^(-age / half_life)` (age in days before the history's last
  day) against unweighted.
- second order, on the steps where no candidate has a count (new territory): a conditional
  logit fitted on the history's steps over the features that need no counts (log centroid
  distance, block step, letter step, same super-zone), against the same with the previous
  step too (cosine of the turn, the same or the other inner-id axis as the previous step).

Standard library only; `lmrrc.py` beside it supplies the split and the zone orders.

  python3 scripts/research/zone_next.py ROUTE_DATA ACTUAL_SEQUENCES STATION...
"""
import collections
import datetime
import json
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lmrrc import centroids, metres, split, top_share, zone_order  # noqa: E402

FRACTION = 0.8
ID = re.compile(r"^(.*)\.(\d+)([A-Za-z])$")


def parts(zone):
    m = ID.match(zone or "")
    return (m.group(1), int(m.group(2)), ord(m.group(3).upper())) if m else None


def step_kind(a, b):
    x, y = parts(a), parts(b)
    if not x or not y or x[0] != y[0]:
        return None
    dn, dl = abs(x[1] - y[1]), abs(x[2] - y[2])
    return "block" if (dn, dl) == (1, 0) else "letter" if (dn, dl) == (0, 1) else None


def test_steps(routes, actual, test):
    """(route, previous zone or None, current zone or "station", candidates, driven next)."""
    for r in test:
        order = ["station"] + zone_order(routes[r]["stops"], actual[r]["actual"])
        left = set(order[1:])
        for i in range(1, len(order)):
            candidates = sorted(left)
            left.discard(order[i])
            if len(candidates) >= 2:
                previous = order[i - 2] if i >= 2 else None
                yield r, previous, order[i - 1], candidates, order[i]


def availability(orders, steps):
    n, both, after = collections.Counter(), collections.Counter(), collections.Counter()
    for order in orders:
        cycle = ["station"] + order + ["station"]
        for a, b in zip(cycle, cycle[1:]):
            n[a, b] += 1
        for i, a in enumerate(order):
            for j, b in enumerate(order):
                both[a, b] += i != j
                after[a, b] += j > i
    hits, total = collections.Counter(), 0
    for _, _, a, candidates, truth in steps:
        raw = {z: n[a, z] for z in candidates}
        if max(raw.values()) == 0:
            continue
        total += 1
        hits["raw"] += top_share(raw, truth)
        for name, denominator in (("C", both), ("D", after)):
            scores = raw if a == "station" else {z: n[a, z] / (denominator[a, z] + 1.0) for z in candidates}
            hits[name] += top_share(scores, truth)
    return total, {k: v / max(total, 1) for k, v in hits.items()}


def recency(routes, actual, history, steps, half_lives):
    day = lambda r: datetime.date.fromisoformat(routes[r]["date_YYYY_MM_DD"]).toordinal()
    last = max(day(r) for r in history)
    out = {}
    for half_life in half_lives:
        n = collections.Counter()
        for r in history:
            w = 1.0 if half_life is None else 2 ** (-(last - day(r)) / half_life)
            cycle = ["station"] + zone_order(routes[r]["stops"], actual[r]["actual"]) + ["station"]
            for a, b in zip(cycle, cycle[1:]):
                n[a, b] += w
        hit = total = 0
        for _, _, a, candidates, truth in steps:
            scores = {z: n[a, z] for z in candidates}
            if max(scores.values()) > 0:
                total += 1
                hit += top_share(scores, truth)
        out[half_life] = hit / max(total, 1)
    return out


def features(c, previous, a, z, second):
    f = [math.log(max(metres(c[a], c[z]), 1.0))]
    kind = step_kind(a, z)
    pa, pz = parts(a), parts(z)
    f += [kind == "block", kind == "letter", bool(pa and pz and pa[0] == pz[0])]
    if second:
        if previous in (None, "station"):
            f += [0.0, False, False]
        else:
            u = ((c[a][1] - c[previous][1]) * math.cos(math.radians(c[a][0])), c[a][0] - c[previous][0])
            v = ((c[z][1] - c[a][1]) * math.cos(math.radians(c[a][0])), c[z][0] - c[a][0])
            nu, nv = math.hypot(*u), math.hypot(*v)
            f.append((u[0] * v[0] + u[1] * v[1]) / (nu * nv) if nu > 0 and nv > 0 else 0.0)
            before = step_kind(previous, a)
            f += [before is not None and before == kind, before is not None and kind is not None and before != kind]
    return [float(x) for x in f]


def logit_data(routes, steps, second):
    data, cache = [], {}
    for r, previous, a, candidates, truth in steps:
        if a == "station":
            continue
        c = cache.setdefault(r, centroids(routes[r]["stops"]))
        data.append(([features(c, previous, a, z, second) for z in candidates], candidates.index(truth)))
    return data


def fit(data, iterations=300, rate=0.5):
    k = len(data[0][0][0])
    w = [0.0] * k
    for _ in range(iterations):
        g = [0.0] * k
        for xs, y in data:
            s = [sum(wi * xi for wi, xi in zip(w, x)) for x in xs]
            top = max(s)
            e = [math.exp(v - top) for v in s]
            z = sum(e)
            for x, ei in zip(xs, e):
                for j in range(k):
                    g[j] -= ei / z * x[j]
            for j in range(k):
                g[j] += xs[y][j]
        w = [wi + rate * gi / len(data) for wi, gi in zip(w, g)]
    return w


def accuracy(data, w):
    hit = 0.0
    for xs, y in data:
        s = [sum(wi * xi for wi, xi in zip(w, x)) for x in xs]
        top = [i for i, v in enumerate(s) if v == max(s)]
        hit += (y in top) / len(top)
    return hit / max(len(data), 1)


def main():
    routes = json.load(open(sys.argv[1]))
    actual = json.load(open(sys.argv[2]))
    half_lives = (None, 30, 14, 7)
    rows = []
    for station in sys.argv[3:]:
        history, test = split(routes, station, FRACTION, actual)
        orders = [zone_order(routes[r]["stops"], actual[r]["actual"]) for r in history]
        steps = list(test_steps(routes, actual, test))
        counted, avail = availability(orders, steps)
        rec = recency(routes, actual, history, steps, half_lives)
        n = collections.Counter()
        for order in orders:
            for a, b in zip(order, order[1:]):
                n[a, b] += 1
        history_steps = list(test_steps(routes, actual, history))
        new_steps = [s for s in steps if max(n[s[2], z] for z in s[3]) == 0]
        logit = []
        for second in (False, True):
            w = fit(logit_data(routes, history_steps, second))
            logit.append(accuracy(logit_data(routes, new_steps, second), w))
        rows.append((station, len(steps), counted, avail, rec, len(logit_data(routes, new_steps, False)), logit))
    print("| station | test steps | with a count | counts | N / (C + 1) | N / (D + 1) | "
          + " | ".join(f"half-life {h} d" for h in half_lives[1:])
          + " | steps without a count | logit, first order | with second order |")
    print("| --- " * (9 + len(half_lives) - 1) + "|")
    for station, steps, counted, avail, rec, new, logit in rows:
        print(f"| {station} | {steps} | {counted} | {avail['raw']:.3f} | {avail['C']:.3f} | {avail['D']:.3f} | "
              + " | ".join(f"{rec[h]:.3f}" for h in half_lives[1:])
              + f" | {new} | {logit[0]:.3f} | {logit[1]:.3f} |")


if __name__ == "__main__":
    main()
