#!/usr/bin/env python3
"""Which steps between adjacent super-zones drivers take, per station: for each arc between
zones of two super-zones of one region whose numbers differ by one (`D-16.2C` -> `D-17.2C`),
by how the inner ids relate (the same inner id, the same block, the same letter, neither),
how many such arcs the routes' zone sets offer (both directions) and what share of them the
driven zone orders (first visits) use; and the share of routes whose zone order leaves a
super-zone and comes back to it later. Standard library only.

  python3 scripts/research/zone_crossings.py ROUTE_DATA ACTUAL_SEQUENCES STATION...
"""
import collections
import json
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lmrrc import zone_order  # noqa: E402

ZONE = re.compile(r"^([A-Za-z]+)-(\d+)\.(\d+)([A-Za-z])$")
KINDS = ["same inner id", "same block", "same letter", "other inner id"]


def kind(a, b):
    x, y = ZONE.match(a), ZONE.match(b)
    if not x or not y or x.group(1) != y.group(1) or abs(int(x.group(2)) - int(y.group(2))) != 1:
        return None
    block, letter = x.group(3) == y.group(3), x.group(4).upper() == y.group(4).upper()
    return KINDS[0] if block and letter else KINDS[1] if block else KINDS[2] if letter else KINDS[3]


def main():
    routes = json.load(open(sys.argv[1]))
    actual = json.load(open(sys.argv[2]))
    print("| station | " + " | ".join(f"{k}: driven / offered" for k in KINDS)
          + " | routes re-entering a super-zone |")
    print("| --- " * (len(KINDS) + 2) + "|")
    for station in sys.argv[3:]:
        offered, driven = collections.Counter(), collections.Counter()
        n_routes = reentered = 0
        for r in routes:
            if routes[r]["station_code"] != station:
                continue
            order = zone_order(routes[r]["stops"], actual[r]["actual"])
            steps = set(zip(order, order[1:]))
            supers = [z.split(".")[0] for z in order]
            runs = [s for i, s in enumerate(supers) if i == 0 or supers[i - 1] != s]
            n_routes += 1
            reentered += len(runs) > len(set(supers))
            for a in order:
                for b in order:
                    k = a != b and kind(a, b)
                    if k:
                        offered[k] += 1
                        driven[k] += (a, b) in steps
        cells = [f"{driven[k]} / {offered[k]} = {driven[k] / max(offered[k], 1):.3f}" for k in KINDS]
        print(f"| {station} | " + " | ".join(cells) + f" | {reentered / max(n_routes, 1):.2f} |")


if __name__ == "__main__":
    main()
