#!/usr/bin/env python3
"""What visiting each zone in one run costs at best: the driven order of each test route
(the chronological split's last 1 - FRACTION per station, by date, departure and id) with
its stops regrouped so that each zone is one run, the zones in first-visit order and each
zone's stops in their driven order (a stop without a zone stays with the stop driven
before it). Every zone tour, ours, the winner's and the driven one given to stage 2, visits
each zone once, so no such method can score better than these proposals.

Writes the test routes' driven sequences and the proposals, to score with
`routelore score --actual OUT/actual.json --proposed OUT/contiguous.json --travel-times ...`.
Standard library only.

  python3 scripts/research/contiguous_bound.py ROUTE_DATA ACTUAL_SEQUENCES OUT_DIR STATION...
"""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lmrrc import split  # noqa: E402

FRACTION = 0.8


def contiguous(stops, driven):
    order = sorted(driven, key=driven.get)
    station, rest = order[0], order[1:]
    zone, last = {}, None
    for s in rest:
        zone[s] = stops[s].get("zone_id") or last
        last = zone[s]
    first_visit = {}
    for s in rest:
        first_visit.setdefault(zone[s], len(first_visit))
    return [station] + sorted(rest, key=lambda s: (first_visit[zone[s]], driven[s]))


def main():
    routes = json.load(open(sys.argv[1]))
    actual = json.load(open(sys.argv[2]))
    out = sys.argv[3]
    os.makedirs(out, exist_ok=True)
    kept, proposed = {}, {}
    for station in sys.argv[4:]:
        for r in split(routes, station, FRACTION, actual)[1]:
            kept[r] = actual[r]
            sequence = contiguous(routes[r]["stops"], actual[r]["actual"])
            proposed[r] = {"proposed": {s: i for i, s in enumerate(sequence)}}
    json.dump(kept, open(os.path.join(out, "actual.json"), "w"))
    json.dump(proposed, open(os.path.join(out, "contiguous.json"), "w"))
    print(f"{len(kept)} test routes written to {out}")


if __name__ == "__main__":
    main()
