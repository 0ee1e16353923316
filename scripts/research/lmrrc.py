"""Shared helpers of the research scripts: reading the LMRRC files' routes the way
routelore does (the chronological split, zone orders, zone centroids, distances).

`split` mirrors the Rust chronological split exactly, so an analysis scores the routes the
figures it is compared with were scored on: `learn::split::split_routes` with
`SplitSpec::Chronological` (src/learn/split.rs), the split `routelore evaluate` and
`routelore train --split chronological:F` use. Its rules, each as the Rust one:

- routes without stops (only the station) are in neither part (`split_routes`'s filter on
  `RouteInstance::is_empty`);
- a station's routes are ordered by `chronological_key`: (date, departure time, route id),
  a missing date or time first;
- the first `floor(n * F + 1e-9)` train (`training_count`: the epsilon keeps a product such
  as 0.8 * 5 = 3.9999... from losing a route), at most n and at least one
  (`.max(1)`: a station with routes always keeps one to train on).

Routes the Rust readers reject (a bad latitude, a non-square matrix, ...) are not filtered
here; on the shared LMRRC data there are none. Better still, where a script compares with
our plans it reads `routelore evaluate --default-only --plans FILE`, which holds exactly the
routes evaluate scored (zone_position.py does).

Standard library only.
"""
import collections
import math

# The epsilon of `training_count` in src/learn/split.rs.
_EPSILON = 1e-9


def zone_order(stops, actual):
    """The zones of a driven (or planned) sequence in first-visit order, the station and
    stops without a zone left out."""
    seq = []
    for s in sorted(actual, key=actual.get):
        zone = stops[s].get("zone_id")
        if stops[s]["type"] != "Station" and zone is not None and zone not in seq:
            seq.append(zone)
    return seq


def has_stops(route):
    """Whether a route has a stop besides its station (`!RouteInstance::is_empty()`)."""
    return any(stop.get("type") != "Station" for stop in route["stops"].values())


def chronological_key(routes, route_id):
    """`learn::split::chronological_key`: (date, departure time, route id), None first."""
    route = routes[route_id]
    date, time = route.get("date_YYYY_MM_DD"), route.get("departure_time_utc")
    return (date is not None, date or "", time is not None, time or "", route_id)


def training_count(n, fraction):
    """`learn::split::training_count`: floor(n * fraction), robust to a product landing just
    below an integer, at most n."""
    return min(math.floor(n * fraction + _EPSILON), n)


def split(routes, station, fraction):
    """A station's (history, test) route ids as `split_routes` cuts them with
    `SplitSpec::Chronological { train_fraction: fraction }`, each part in time order."""
    ids = [r for r in routes if routes[r]["station_code"] == station and has_stops(routes[r])]
    ids.sort(key=lambda r: chronological_key(routes, r))
    k = max(training_count(len(ids), fraction), 1)
    return ids[:k], ids[k:]


def fraction_and_stations(args, default=0.8):
    """The optional FRACTION that may lead the STATION arguments, and the stations."""
    if args and args[0].replace(".", "", 1).isdigit():
        return float(args[0]), args[1:]
    return default, args


def centroids(stops):
    """Each zone's centroid (mean latitude and longitude of its stops)."""
    points = collections.defaultdict(list)
    for stop in stops.values():
        if stop.get("zone_id"):
            points[stop["zone_id"]].append((stop["lat"], stop["lng"]))
    return {z: (sum(p[0] for p in ps) / len(ps), sum(p[1] for p in ps) / len(ps))
            for z, ps in points.items()}


def metres(a, b):
    """Great-circle distance of two (lat, lng) points in metres (haversine)."""
    la1, lo1, la2, lo2 = map(math.radians, (*a, *b))
    h = math.sin((la2 - la1) / 2) ** 2 + math.cos(la1) * math.cos(la2) * math.sin((lo2 - lo1) / 2) ** 2
    return 2 * 6371000 * math.asin(math.sqrt(h))


def top_share(scores, truth):
    """1/k when `truth` is among the k best-scored candidates, else 0 (ties share)."""
    best = max(scores.values())
    top = [z for z, v in scores.items() if v == best]
    return (truth in top) / len(top)
