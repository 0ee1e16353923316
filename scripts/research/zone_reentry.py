#!/usr/bin/env python3
"""Does a zone whose stops lie apart get re-entered? For every route of a station and every
zone with at least two stops: whether the driven sequence visits the zone in more than one
run (a re-entry), and whether the zone's stops split into more than one group when stops
closer than GAP metres are linked (single linkage). Per station and gap: the re-entered
share, the split share, and the precision and recall of "split => re-entered"; a precision
at the re-entered share means the separation does not predict the re-entry.
Standard library only.

  python3 scripts/research/zone_reentry.py ROUTE_DATA ACTUAL_SEQUENCES STATION...
"""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lmrrc import metres  # noqa: E402

GAPS = (100, 200, 400)


def groups(points, gap):
    """The number of single-linkage groups of `points` at `gap` metres."""
    left, count = set(range(len(points))), 0
    while left:
        count += 1
        todo = [left.pop()]
        while todo:
            i = todo.pop()
            near = [j for j in left if metres(points[i], points[j]) < gap]
            left.difference_update(near)
            todo += near
    return count


def zone_runs(stops, driven):
    """Each zone's number of runs in the driven sequence (stops without a zone skipped)."""
    runs, last = {}, None
    for s in sorted(driven, key=driven.get):
        zone = stops[s].get("zone_id")
        if stops[s]["type"] == "Station" or not zone:
            continue
        if zone != last:
            runs[zone] = runs.get(zone, 0) + 1
        last = zone
    return runs


def main():
    routes = json.load(open(sys.argv[1]))
    actual = json.load(open(sys.argv[2]))
    print("| station | zones with >= 2 stops | re-entered | "
          + " | ".join(f"{g} m: split / precision / recall" for g in GAPS) + " |")
    print("| --- " * (3 + len(GAPS)) + "|")
    for station in sys.argv[3:]:
        zones = reentered = 0
        split = {g: 0 for g in GAPS}
        both = {g: 0 for g in GAPS}
        for r in sorted(r for r in routes if routes[r]["station_code"] == station):
            stops = routes[r]["stops"]
            runs = zone_runs(stops, actual[r]["actual"])
            for zone, n in runs.items():
                points = [(v["lat"], v["lng"]) for v in stops.values()
                          if v.get("zone_id") == zone and v["type"] != "Station"]
                if len(points) < 2:
                    continue
                zones += 1
                reentered += n > 1
                for g in GAPS:
                    apart = groups(points, g) > 1
                    split[g] += apart
                    both[g] += apart and n > 1
        cells = [f"{split[g] / zones:.3f} / {both[g] / max(split[g], 1):.3f} / "
                 f"{both[g] / max(reentered, 1):.3f}" for g in GAPS]
        print(f"| {station} | {zones} | {reentered / zones:.3f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
