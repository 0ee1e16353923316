#!/usr/bin/env python3
"""How far planned zone orders are from the driven ones: for each route of a
route_data.json, the zones in first-visit order of the proposed and of the actual stop
sequence, the Kendall tau over the zones both visit (1: same order, -1: reversed), and a
summary (exact orders, tau < 0, deciles). Standard library only.

  python3 scripts/research/zone_tau.py ROUTE_DATA PROPOSED_SEQUENCES ACTUAL_SEQUENCES
"""
import itertools
import json
import sys


def zone_sequence(stops, order):
    seq = []
    for s in order:
        zone = stops[s].get("zone_id")
        if stops[s]["type"] != "Station" and zone is not None and zone not in seq:
            seq.append(zone)
    return seq


def kendall_tau(truth, planned):
    pos = {z: i for i, z in enumerate(planned)}
    common = [z for z in truth if z in pos]
    pairs = list(itertools.combinations(common, 2))
    agree = sum(1 for x, y in pairs if pos[x] < pos[y])
    return (2 * agree - len(pairs)) / max(1, len(pairs))


def by_position(positions):
    return sorted(positions, key=lambda s: positions[s])


def main(route_data, proposed, actual):
    routes = json.load(open(route_data))
    prop = json.load(open(proposed))
    act = json.load(open(actual))
    taus, exact = [], 0
    for rid, route in routes.items():
        truth = zone_sequence(route["stops"], by_position(act[rid]["actual"]))
        planned = zone_sequence(route["stops"], by_position(prop[rid]["proposed"]))
        taus.append(kendall_tau(truth, planned))
        exact += truth == planned
    taus.sort()
    n = len(taus)
    print(f"routes {n}, zone order exact {exact}, tau < 0: {sum(t < 0 for t in taus)}, "
          f"median tau {taus[n // 2]:.2f}")
    print("tau deciles", [round(taus[n * k // 10], 2) for k in range(10)])


if __name__ == "__main__":
    main(*sys.argv[1:4])
