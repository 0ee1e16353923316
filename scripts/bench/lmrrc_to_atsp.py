#!/usr/bin/env python3
"""Extract real LMRRC travel-time matrices as TSPLIB ATSP files (EXPLICIT FULL_MATRIX).

Deterministic choice: the first COUNT routes, by route id, whose matrix has between
MIN_NODES and MAX_NODES nodes (station included). Node 1 of each file is the station,
then the drop-offs sorted by stop id. Travel times (decimal seconds) are written in
centiseconds rounded to integers, so routelore and OR-Tools (which needs integer arc
costs) solve the very same integer matrix; the diagonal is written as 0.

usage: scripts/bench/lmrrc_to_atsp.py OUT_DIR [--count 20] [--min-nodes 110] [--max-nodes 220]
"""
import argparse
import gzip
import json
import os

LMRRC = os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "data", "lmrrc")
SCALE = 100  # seconds -> centiseconds


def station_of(stops):
    stations = [s for s, v in stops.items() if v.get("type") == "Station"]
    if len(stations) != 1:
        raise ValueError(f"expected one station, found {stations}")
    return stations[0]


def write_atsp(path, name, comment, matrix):
    n = len(matrix)
    with open(path, "w") as f:
        f.write(f"NAME: {name}\nTYPE: ATSP\nCOMMENT: {comment}\nDIMENSION: {n}\n")
        f.write("EDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: FULL_MATRIX\n")
        f.write("EDGE_WEIGHT_SECTION\n")
        for row in matrix:
            f.write(" ".join(str(v) for v in row) + "\n")
        f.write("EOF\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir")
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--min-nodes", type=int, default=110)
    ap.add_argument("--max-nodes", type=int, default=220)
    ap.add_argument("--lmrrc", default=LMRRC)
    args = ap.parse_args()

    with open(os.path.join(args.lmrrc, "route_data.json")) as f:
        routes = json.load(f)
    with gzip.open(os.path.join(args.lmrrc, "travel_times.json.gz"), "rt") as f:
        travel = json.load(f)

    chosen = [
        r for r in sorted(travel)
        if args.min_nodes <= len(travel[r]) <= args.max_nodes
    ][: args.count]
    os.makedirs(args.out_dir, exist_ok=True)
    names = set()
    for route in chosen:
        times = travel[route]
        station = station_of(routes[route]["stops"])
        nodes = [station] + sorted(s for s in times if s != station)
        matrix = [
            [0 if a == b else round(times[a][b] * SCALE) for b in nodes] for a in nodes
        ]
        name = "lm_" + route.removeprefix("RouteID_")[:8]
        if name in names:
            raise ValueError(f"name clash: {name}")
        names.add(name)
        comment = f"{route} travel times in centiseconds, node 1 = station {station}"
        write_atsp(os.path.join(args.out_dir, name + ".atsp"), name, comment, matrix)
        print(f"{name}\t{route}\t{len(nodes)}")


if __name__ == "__main__":
    main()
