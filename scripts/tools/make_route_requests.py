#!/usr/bin/env python3
"""Request bodies for the HTTP service, cut from a data set in the challenge's formats
(a `routelore synth` directory or ../shared/data/lmrrc).

  make_route_requests.py DATA_DIR OUT_DIR [--min-stops N] [--max-stops N] [--limit N]
      [--stations A,B] [--history-stations A,B] [--batch N] [--seed N]

writes into OUT_DIR:
  route-NNN.json       one POST /route body per route with travel times (station + stops
                       + the route's own travel_times map-of-maps), stop counts in range
  routes-batch.json    a POST /routes body with the first --batch of them (if --batch)
  history.json         a POST /history body: route_data + actual_sequences (+ travel_times)
                       of the --history-stations (if given)
  score.json           a POST /score body: actual vs. proposed (stops in input order)
                       for the first routes (with travel times)
Stop counts include the station, as in the data's README. Deterministic: routes sorted by id.
"""
import argparse
import gzip
import json
import os
import random


def load(data_dir, name):
    for candidate in (name, name + ".gz"):
        path = os.path.join(data_dir, candidate)
        if os.path.exists(path):
            opener = gzip.open if candidate.endswith(".gz") else open
            with opener(path, "rt", encoding="utf-8") as f:
                return json.load(f)
    return {}


def route_request(route_id, route, matrix):
    station_id = next(s for s, v in route["stops"].items() if v["type"] == "Station")
    station = route["stops"][station_id]
    stops = [
        {"id": sid, "lat": s["lat"], "lng": s["lng"], "zone_id": s.get("zone_id")}
        for sid, s in sorted(route["stops"].items())
        if sid != station_id
    ]
    return {
        "route_id": route_id,
        "station": {"id": station_id, "code": route["station_code"],
                    "lat": station["lat"], "lng": station["lng"]},
        "stops": stops,
        "travel_times": matrix,
    }


def write(path, body):
    with open(path, "w", encoding="utf-8") as f:
        json.dump(body, f, separators=(",", ":"))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("data_dir")
    p.add_argument("out_dir")
    p.add_argument("--min-stops", type=int, default=0)
    p.add_argument("--max-stops", type=int, default=10**9)
    p.add_argument("--limit", type=int, default=20, help="route bodies to write")
    p.add_argument("--stations", default="", help="only routes of these stations")
    p.add_argument("--history-stations", default="", help="write history.json for these")
    p.add_argument("--batch", type=int, default=0)
    p.add_argument("--score-routes", type=int, default=3)
    p.add_argument("--seed", type=int, default=0, help="shuffles which routes are picked")
    args = p.parse_args()

    route_data = load(args.data_dir, "route_data.json")
    actual = load(args.data_dir, "actual_sequences.json")
    travel = load(args.data_dir, "travel_times.json")
    stations = set(filter(None, args.stations.split(",")))
    os.makedirs(args.out_dir, exist_ok=True)

    picked = [
        rid for rid in sorted(route_data)
        if rid in travel
        and args.min_stops <= len(route_data[rid]["stops"]) <= args.max_stops
        and (not stations or route_data[rid]["station_code"] in stations)
    ]
    random.Random(args.seed).shuffle(picked)
    picked = picked[: args.limit]
    bodies = [route_request(rid, route_data[rid], travel[rid]) for rid in picked]
    for i, body in enumerate(bodies):
        write(os.path.join(args.out_dir, f"route-{i:03d}.json"), body)
    if args.batch:
        write(os.path.join(args.out_dir, "routes-batch.json"), {"routes": bodies[: args.batch]})

    history = set(filter(None, args.history_stations.split(",")))
    if history:
        ids = [rid for rid in sorted(route_data)
               if route_data[rid]["station_code"] in history and rid in actual]
        write(os.path.join(args.out_dir, "history.json"), {
            "route_data": {rid: route_data[rid] for rid in ids},
            "actual_sequences": {rid: actual[rid] for rid in ids},
            "travel_times": {rid: travel[rid] for rid in ids if rid in travel},
        })

    scored = picked[: args.score_routes]
    if scored:
        write(os.path.join(args.out_dir, "score.json"), {
            "actual_sequences": {rid: actual[rid] for rid in scored},
            "proposed_sequences": {rid: {"proposed": {s: i for i, s in enumerate(
                [b["station"]["id"] for b in bodies if b["route_id"] == rid]
                + [st["id"] for b in bodies if b["route_id"] == rid for st in b["stops"]])}}
                for rid in scored},
            "travel_times": {rid: travel[rid] for rid in scored},
        })
    print(f"wrote {len(bodies)} route bodies to {args.out_dir}"
          f" (stops {min((len(b['stops']) + 1 for b in bodies), default=0)}"
          f"..{max((len(b['stops']) + 1 for b in bodies), default=0)})")


if __name__ == "__main__":
    main()
