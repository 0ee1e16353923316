#!/usr/bin/env python3
"""Which steps of the inner-id grid drivers take, per station: for each kind of arc
between two zones of one super-zone (`D-16.2C` = super-zone `D-16`, block 2, letter C),
how many such arcs the routes' zone sets offer (both directions) and what share of them
the driven zone orders (first visits) use. The block step (same letter, block +-1) is the
`block_step` stage-1 feature; the letter step (same block, letter +-1) is the other kind of
`neighbour_id`. Standard library only.

  python3 scripts/research/zone_steps.py ROUTE_DATA ACTUAL_SEQUENCES [STATION ...]
"""
import collections
import json
import re
import sys

from lmrrc import zone_order

ZONE = re.compile(r"^(.+)\.(\d+)([A-Za-z])$")
KINDS = ["block step", "letter step", "diagonal", "same letter, block 2+",
         "same block, letter 2+", "other, same super-zone"]


def kind(a, b):
    x, y = ZONE.match(a), ZONE.match(b)
    if not x or not y or x.group(1) != y.group(1):
        return None
    blocks = abs(int(x.group(2)) - int(y.group(2)))
    letters = abs(ord(x.group(3).upper()) - ord(y.group(3).upper()))
    if (blocks, letters) == (1, 0):
        return "block step"
    if (blocks, letters) == (0, 1):
        return "letter step"
    if (blocks, letters) == (1, 1):
        return "diagonal"
    if letters == 0:
        return "same letter, block 2+"
    if blocks == 0:
        return "same block, letter 2+"
    return "other, same super-zone"


def main():
    routes = json.load(open(sys.argv[1]))
    actual = json.load(open(sys.argv[2]))
    wanted = set(sys.argv[3:])
    offered = collections.Counter()
    used = collections.Counter()
    for rid, route in routes.items():
        station = route["station_code"]
        if wanted and station not in wanted:
            continue
        order = zone_order(route["stops"], actual[rid]["actual"])
        for a in order:
            for b in order:
                k = a != b and kind(a, b)
                if k:
                    offered[station, k] += 1
        for a, b in zip(order, order[1:]):
            k = kind(a, b)
            if k:
                used[station, k] += 1
    print("| station | " + " | ".join(KINDS) + " |")
    print("| --- |" + " --- |" * len(KINDS))
    for station in sorted({s for s, _ in offered}):
        cells = []
        for k in KINDS:
            n = offered[station, k]
            cells.append(f"{used[station, k] / n:.3f} of {n}" if n else "-")
        print(f"| {station} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
