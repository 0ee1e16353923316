#!/usr/bin/env python3
"""Solve every TSPLIB ATSP file (EXPLICIT FULL_MATRIX, integer weights) in a directory
with OR-Tools' routing solver: PATH_CHEAPEST_ARC first solution, GUIDED_LOCAL_SEARCH
metaheuristic, a wall-clock time limit, one vehicle starting and ending at node 0.
One JSON object per instance and time limit on stdout.

usage: scripts/bench/ortools_peer.py DIR --time-limit-s 1,30
"""
import argparse
import json
import os
import time

from ortools.constraint_solver import pywrapcp, routing_enums_pb2


def read_full_matrix(path):
    """The NAME and the matrix of an EXPLICIT FULL_MATRIX file (the only form written by
    scripts/bench/lmrrc_to_atsp.py and used by TSPLIB's ATSP set)."""
    header, values, in_section = {}, [], False
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line == "EOF":
                continue
            if line.startswith("EDGE_WEIGHT_SECTION"):
                in_section = True
            elif in_section:
                values.extend(int(float(v)) for v in line.split())
            else:
                key, _, value = line.partition(":")
                header[key.strip()] = value.strip()
    if header.get("EDGE_WEIGHT_FORMAT") != "FULL_MATRIX":
        raise ValueError(f"{path}: only EXPLICIT FULL_MATRIX is supported")
    n = int(header["DIMENSION"])
    if len(values) != n * n:
        raise ValueError(f"{path}: {len(values)} weights, {n * n} expected")
    return header.get("NAME", os.path.basename(path)), [values[i * n:(i + 1) * n] for i in range(n)]


def solve(matrix, time_limit_s):
    n = len(matrix)
    manager = pywrapcp.RoutingIndexManager(n, 1, 0)
    routing = pywrapcp.RoutingModel(manager)

    # The matrix lives on the C++ side: no Python call per arc evaluation, so the time
    # limit buys OR-Tools as much search as it can do.
    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitMatrix(matrix))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    )
    params.time_limit.FromMilliseconds(int(time_limit_s * 1000))
    start = time.perf_counter()
    assignment = routing.SolveWithParameters(params)
    ms = (time.perf_counter() - start) * 1e3
    if assignment is None:
        raise RuntimeError("OR-Tools found no solution")
    tour, index = [], routing.Start(0)
    while not routing.IsEnd(index):
        tour.append(manager.IndexToNode(index))
        index = assignment.Value(routing.NextVar(index))
    cost = sum(matrix[a][b] for a, b in zip(tour, tour[1:] + tour[:1]))
    return tour, cost, ms


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--time-limit-s", default="1,30")
    args = ap.parse_args()
    limits = [float(t) for t in args.time_limit_s.split(",")]
    files = sorted(f for f in os.listdir(args.dir) if f.endswith(".atsp"))
    for limit in limits:
        for f in files:
            name, matrix = read_full_matrix(os.path.join(args.dir, f))
            tour, cost, ms = solve(matrix, limit)
            row = {"instance": name, "n": len(matrix), "time_limit_s": limit,
                   "cost": cost, "ms": ms, "tour": tour}
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
