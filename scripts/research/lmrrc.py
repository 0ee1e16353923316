"""Shared helpers of the research scripts: reading the LMRRC files' routes the way
routelore does (the chronological split, zone orders, zone centroids, distances).

`split` mirrors the Rust chronological split exactly, so an analysis scores the routes the
figures it is compared with were scored on: `learn::split::split_routes` with
`SplitSpec::Chronological` (src/learn/split.rs), the split `routelore evaluate` and
`routelore train --split chronological:F` use (and the service's holdout, with
F = 1 - holdout_fraction). Its rules, each as the Rust one:

- a route is one of its station's (`station_code`) routes only if the Rust reader would
  build it: a station code, exactly one stop of type `Station` (`build_instance`) and,
  when `actual` is given, a driven order over exactly the route's stops
  (`attach_driven_orders`, `driven_route`);
- routes without stops (only the station) are in neither part (`split_routes`'s filter on
  `RouteInstance::is_empty`);
- a station's routes are ordered by `chronological_key`: (date, departure time, route id),
  a missing date or time first (`null` or `NaN`, which the Rust reader rewrites to
  `null`), strings compared as Rust compares `&str` (UTF-8 byte order is code-point
  order, Python's);
- the first `floor(n * F + 1e-9)` train (`training_count`: the epsilon keeps a product such
  as 0.8 * 5 = 3.9999... from losing a route), at most n and at least one
  (`.max(1)`: a station with routes always keeps one to train on); the rest are the test
  routes, in time order.

Not mirrored: the value checks of the Rust reader (a latitude out of range, a position that
is not a number, a non-square matrix, ...), which reject a route there and not here.

Checked on 2026-12-25 against `target/debug/routelore evaluate --data ../shared/data/lmrrc
--stations DLA3,DSE2,DBO1 --split chronological:F --default-only --plans FILE --json FILE`
(a debug build of main, whose src/learn/split.rs cuts as described here): per station the
test route ids of `split(routes, station, F, actual)` are exactly evaluate's scored test
routes, in the same time order, and the history sizes add up to evaluate's training count.
At F = 0.8: DLA3 204 + 51, DSE2 100 + 25, DBO1 48 + 12 (352 training, 88 test routes); at
F = 0.7: 178 + 77, 87 + 38, 42 + 18 (307, 133). The same without `actual`. Better still,
where a script compares with our plans it reads `routelore evaluate --default-only --plans
FILE`, which holds exactly the routes evaluate scored (zone_position.py does).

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


def readable(route, sequence=None):
    """Whether the Rust reader builds the route: a station code, exactly one `Station` stop
    and, when its driven `sequence` ({stop: position}, or None when it has none) is given,
    positions for exactly its stops."""
    stops = route.get("stops") or {}
    stations = [s for s in stops.values() if s.get("type") == "Station"]
    if route.get("station_code") is None or len(stations) != 1:
        return False
    return sequence is None or set(sequence) == set(stops)


def _text(value):
    """A date or time as the Rust reader keeps it: a string, or missing (None, NaN)."""
    return value if isinstance(value, str) else None


def chronological_key(routes, route_id):
    """`learn::split::chronological_key`: (date, departure time, route id), None first."""
    route = routes[route_id]
    date, time = _text(route.get("date_YYYY_MM_DD")), _text(route.get("departure_time_utc"))
    return (date is not None, date or "", time is not None, time or "", route_id)


def training_count(n, fraction):
    """`learn::split::training_count`: floor(n * fraction), robust to a product landing just
    below an integer, at most n."""
    return min(math.floor(n * fraction + _EPSILON), n)


def split(routes, station, fraction, actual=None):
    """A station's (history, test) route ids as `split_routes` cuts them with
    `SplitSpec::Chronological { train_fraction: fraction }`, each part in time order.
    With `actual` (actual_sequences.json), routes the Rust loader drops for want of a
    matching driven order are left out too, as `routelore evaluate` leaves them out."""
    def kept(r):
        if actual is None:
            sequence = None
        elif r in actual:
            sequence = actual[r].get("actual") or {}
        else:
            return False
        route = routes[r]
        return route.get("station_code") == station and readable(route, sequence) and has_stops(route)

    ids = [r for r in routes if kept(r)]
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
