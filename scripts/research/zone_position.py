#!/usr/bin/env python3
"""Does a zone's typical place in the history's routes say where it comes in a new one?
On the chronological split (the history is each station's first FRACTION of routes by date,
departure and id), every pair of zones of a test route (zones in first-visit order) is put
in one of three kinds: seen together in some history route, both known but never together,
and with a zone the history never saw. For each kind, the share of pairs in the driver's
order for our plan (PLANS, as `routelore evaluate --default-only --plans` writes them), for
the history's majority order of the pair (seen together; ties count a half), and for the
typical-position prior, each zone's mean first-visit position normalised to [0, 1], and
its reverse (never together). Last, how often the plan goes round the way the driver did
(the sign of the area of the zone centroids' tour from the station), beside how often the
history's majority way round does (a station's habit of direction), and the share of test
routes that go round clockwise, driven and planned. The pairs with an unseen zone are also
split by whether the plan goes round as the driver did.
Standard library only.

  python3 scripts/research/zone_position.py ROUTE_DATA ACTUAL_SEQUENCES PLANS [FRACTION] STATION...
"""
import collections
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lmrrc import centroids, fraction_and_stations, split, zone_order  # noqa: E402
from zone_turns import area, plane  # noqa: E402

KINDS = ("seen together", "never together", "an unseen zone")


def sequence(entry):
    """A plan or a driven route as {stop: position}, either file's shape."""
    return entry.get("proposed", entry.get("actual", entry))


def history_of(routes, actual, ids):
    before, together, positions = collections.Counter(), set(), collections.defaultdict(list)
    for r in ids:
        order = zone_order(routes[r]["stops"], actual[r]["actual"])
        for i, a in enumerate(order):
            positions[a].append(i / max(len(order) - 1, 1))
            for b in order[i + 1:]:
                before[a, b] += 1
                together.add(frozenset((a, b)))
    mean = {z: sum(p) / len(p) for z, p in positions.items()}
    return before, together, mean


def clockwise(stops, order):
    station = next(v for v in stops.values() if v["type"] == "Station")
    c = centroids(stops)
    return area(plane([(station["lat"], station["lng"])] + [c[z] for z in order])) < 0


def main():
    routes = json.load(open(sys.argv[1]))
    actual = json.load(open(sys.argv[2]))
    plans = json.load(open(sys.argv[3]))
    fraction, stations = fraction_and_stations(sys.argv[4:])
    print("| station | test routes | seen together: pairs / plan / history majority "
          "| never together: pairs / plan / prior / reversed prior "
          "| an unseen zone: pairs / plan / plan on routes gone round as the driver / the other way | goes round as the driver: plan / history majority | clockwise: driven / planned |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for station in stations:
        history, test = split(routes, station, fraction, actual)
        before, together, mean = history_of(routes, actual, history)
        turns = [clockwise(routes[r]["stops"], zone_order(routes[r]["stops"], actual[r]["actual"]))
                 for r in history]
        habit = sum(turns) > len(turns) / 2
        pairs, plan_right = collections.Counter(), collections.Counter()
        unseen_pairs, unseen_right = collections.Counter(), collections.Counter()
        majority = prior = 0.0
        routed = same_way = as_habit = driven_cw = planned_cw = 0
        for r in test:
            if r not in plans:
                continue
            stops = routes[r]["stops"]
            truth = zone_order(stops, actual[r]["actual"])
            ours = zone_order(stops, sequence(plans[r]))
            place = {z: i for i, z in enumerate(ours)}
            routed += 1
            way, planned = clockwise(stops, truth), clockwise(stops, ours)
            same_way += way == planned
            as_habit += way == habit
            driven_cw += way
            planned_cw += planned
            for i, a in enumerate(truth):
                for b in truth[i + 1:]:
                    kind = (KINDS[0] if frozenset((a, b)) in together
                            else KINDS[1] if a in mean and b in mean else KINDS[2])
                    pairs[kind] += 1
                    plan_right[kind] += place[a] < place[b]
                    if kind == KINDS[2]:
                        unseen_pairs[way == planned] += 1
                        unseen_right[way == planned] += place[a] < place[b]
                    if kind == KINDS[0]:
                        ab, ba = before[a, b], before[b, a]
                        majority += 1.0 if ab > ba else 0.5 if ab == ba else 0.0
                    elif kind == KINDS[1]:
                        prior += (1.0 if mean[a] < mean[b]
                                  else 0.5 if mean[a] == mean[b] else 0.0)
        n = lambda k: max(pairs[k], 1)
        print(f"| {station} | {routed} "
              f"| {pairs[KINDS[0]]} / {plan_right[KINDS[0]] / n(KINDS[0]):.3f} / "
              f"{majority / n(KINDS[0]):.3f} "
              f"| {pairs[KINDS[1]]} / {plan_right[KINDS[1]] / n(KINDS[1]):.3f} / "
              f"{prior / n(KINDS[1]):.3f} / {1 - prior / n(KINDS[1]):.3f} "
              f"| {pairs[KINDS[2]]} / {plan_right[KINDS[2]] / n(KINDS[2]):.3f} / "
              f"{unseen_right[True] / max(unseen_pairs[True], 1):.3f} ({unseen_pairs[True]}) / "
              f"{unseen_right[False] / max(unseen_pairs[False], 1):.3f} ({unseen_pairs[False]}) "
              f"| {same_way / max(routed, 1):.3f} / {as_habit / max(routed, 1):.3f} "
              f"| {driven_cw / max(routed, 1):.3f} / {planned_cw / max(routed, 1):.3f} |")


if __name__ == "__main__":
    main()
