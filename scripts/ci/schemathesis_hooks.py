"""Schemathesis hooks (scripts/ci/schemathesis.sh loads them): the request rules of openapi.yaml
that JSON Schema cannot say, applied to the *positive* cases only, so that a schema-valid
request is also a valid one.

Each rule is written in the spec's descriptions and checked by the server with a 422 naming
the field (tests/api/errors.rs): distinct node ids and a travel-time matrix covering them on
POST /route, time windows that do not end before they start and come with a
`departure_time`, a scorable reference side on
POST /score, `from_date` not after `to_date` and one body per Idempotency-Key on POST /train,
and in GET /history's query `from_date` not after `to_date` and a `cursor` that is a
`next_cursor` of the server's (in the server's form, around the generated text).
Negative cases are left alone, and no check is switched off. Two kinds of failure are judged
by the spec's own words instead (`filter_failure`): POST /routes validates each entry on its
own, so a batch whose only invalid parts are entries is answered 200 with an `error` result
for each of them, not rejected; and the only route ids a POST /history answer carries are
those of the routes it `rejected`, so the link schemathesis infers from them to
GET /history/{route_id} leads to a route that was never stored (404 is right there).
"""

import re
import uuid

import jsonschema_rs
import schemathesis

_TIMESTAMP = re.compile(
    r"^(\d{4})-(\d{2})-(\d{2})[Tt ](\d{2}):(\d{2}):(\d{2})(?:\.\d+)?(?:[Zz]|([+-])(\d{2}):(\d{2}))$"
)


@schemathesis.hook
def map_case(context, case):
    meta = case.meta
    if meta is None or not meta.generation.mode.is_positive:
        return case
    key = (case.operation.method.upper(), case.operation.path)
    if isinstance(case.query, dict) and key in _QUERY_REPAIRS:
        _QUERY_REPAIRS[key](case)
    if not isinstance(case.body, dict):
        return case
    repair = _REPAIRS.get(key)
    if repair is not None:
        repair(case)
    return case


def _route(case):
    _route_body(case.body)


def _routes(case):
    # Entries are validated one by one (an invalid one gets an error result): repairing the
    # ones that are route requests gets them routed.
    for entry in case.body.get("routes") or []:
        if isinstance(entry, dict):
            _route_body(entry)


def _route_body(body):
    station, stops = body.get("station"), body.get("stops")
    if not isinstance(station, dict) or not isinstance(stops, list):
        return
    if not all(isinstance(stop, dict) and isinstance(stop.get("id"), str) for stop in stops):
        return
    ids = _unique_ids(station, stops)
    for stop in stops:
        if isinstance(stop, dict) and isinstance(stop.get("time_window"), dict):
            _order_window(stop["time_window"])
    # A stop's window needs the route's departure (its description says so).
    windowed = any(isinstance(s, dict) and isinstance(s.get("time_window"), dict) for s in stops)
    if windowed and not isinstance(body.get("departure_time"), str):
        body["departure_time"] = "2018-07-27T15:00:00Z"
    times = body.get("travel_times")
    if isinstance(times, list):
        body["travel_times"] = _matrix(_numbers(times), len(ids))
    elif isinstance(times, dict):
        body["travel_times"] = _map_of_maps(_numbers(times), ids)


def _unique_ids(station, stops):
    """Node ids made distinct (the station's is `id`, else `code`); returns them in node order."""
    node = station.get("id") if isinstance(station.get("id"), str) else station.get("code")
    seen = {node}
    ids = [node]
    for i, stop in enumerate(stops):
        stop_id = stop["id"]
        while stop_id in seen:
            stop_id = f"{stop_id}~{i}"
        stop["id"] = stop_id
        seen.add(stop_id)
        ids.append(stop_id)
    return ids


def _numbers(value):
    """The non-negative numbers anywhere in a generated value, to reuse as travel times."""
    if isinstance(value, bool):
        return []
    if isinstance(value, (int, float)):
        return [value] if value >= 0 else []
    items = value.values() if isinstance(value, dict) else value if isinstance(value, list) else []
    return [n for item in items for n in _numbers(item)]


def _cycle(numbers):
    numbers = numbers or [1.0]
    i = 0
    while True:
        yield numbers[i % len(numbers)]
        i += 1


def _matrix(numbers, n):
    cells = _cycle(numbers)
    return [[0 if i == j else next(cells) for j in range(n)] for i in range(n)]


def _map_of_maps(numbers, ids):
    cells = _cycle(numbers)
    return {a: {b: next(cells) for b in ids if b != a} for a in ids}


def _instant(text):
    m = _TIMESTAMP.match(text) if isinstance(text, str) else None
    if m is None:
        return None
    y, mo, d, h, mi, s = (int(g) for g in m.groups()[:6])
    offset = 0 if m.group(7) is None else (1 if m.group(7) == "+" else -1) * (
        int(m.group(8)) * 60 + int(m.group(9))
    )
    # Days from the civil date (proleptic Gregorian), as the server counts them.
    y2 = y - (mo <= 2)
    era = y2 // 400
    yoe = y2 - era * 400
    doy = (153 * (mo + (-3 if mo > 2 else 9)) + 2) // 5 + d - 1
    days = era * 146097 + yoe * 365 + yoe // 4 - yoe // 100 + doy - 719468
    return days * 86400 + h * 3600 + mi * 60 + s - offset * 60


def _order_window(window):
    start, end = _instant(window.get("start")), _instant(window.get("end"))
    if start is not None and end is not None and end < start:
        window["start"], window["end"] = window["end"], window["start"]


def _score(case):
    body = case.body
    actual, times = body.get("actual_sequences"), body.get("travel_times")
    if not isinstance(actual, dict):
        return
    for route, entry in actual.items():
        # A route without "actual" has no stops (it is still scored, against its matrix).
        positions = entry.get("actual", {}) if isinstance(entry, dict) else None
        if not isinstance(positions, dict):
            continue
        # The actual side is the reference: exactly the positions 0..n-1.
        entry["actual"] = {stop: i for i, stop in enumerate(positions)}
        if isinstance(times, dict) and isinstance(times.get(route), dict):
            stops = list(positions)
            cells = _cycle(_numbers(times[route]))
            times[route] = {a: {b: (0 if a == b else next(cells)) for b in stops} for a in stops}


def _train(case):
    body = case.body
    start, end = body.get("from_date"), body.get("to_date")
    if isinstance(start, str) and isinstance(end, str) and start > end:
        body["from_date"], body["to_date"] = end, start
    headers = case.headers or {}
    for name in list(headers):
        if name.lower() == "idempotency-key" and isinstance(headers[name], str):
            # A key is one body's: a fresh suffix per case keeps generated keys apart.
            headers[name] = f"{headers[name][:200]}-{uuid.uuid4().hex}"


_REPAIRS = {
    ("POST", "/route"): _route,
    ("POST", "/routes"): _routes,
    ("POST", "/score"): _score,
    ("POST", "/train"): _train,
}


def _history_query(case):
    # GET /history's date range, like POST /train's: `from_date` not after `to_date`.
    query = case.query
    start, end = query.get("from_date"), query.get("to_date")
    if isinstance(start, str) and isinstance(end, str) and start > end:
        query["from_date"], query["to_date"] = end, start
    # `cursor` is a `next_cursor` the server gave (its description); any other text is
    # rightly a 422. A positive case gets the server's form around the generated text as
    # the last route id (n1.<no date>.<its UTF-8 in hex>: src/service/http/history_cursor.rs),
    # so the keyset query still meets arbitrary route ids.
    cursor = query.get("cursor")
    if isinstance(cursor, str) and cursor:
        query["cursor"] = "n1.." + cursor.encode("utf-8").hex()


_QUERY_REPAIRS = {
    ("GET", "/history"): _history_query,
}


@schemathesis.hook
def filter_failure(context, failure, case, response):
    """Keeps every failure but the two the module's docstring names."""
    if _rejected_route_not_found(failure):
        return False
    return not _entries_answered_one_by_one(failure, case, response)


def _rejected_route_not_found(failure):
    """"Created resource not found" for GET /history/{route_id} after POST /history: the
    POST's answer names only the routes it did not store (`rejected[].route_id`)."""
    return (
        getattr(failure, "created_with", None) == "POST /history"
        and getattr(failure, "not_available_with", None) == "GET /history/{route_id}"
    )


def _entries_answered_one_by_one(failure, case, response):
    """"Schema-violating request accepted" on a POST /routes batch whose top level is valid
    and whose every entry that is not a RouteRequest got an `error` result, as
    RoutesRequest's description promises. An entry breaking the schema that was routed, or a
    broken top level accepted, is still a failure."""
    if "negative_data_rejection" not in getattr(failure, "checks", ()):
        return False
    if (case.operation.method.upper(), case.operation.path) != ("POST", "/routes"):
        return False
    body = case.body
    if not isinstance(body, dict) or set(body) != {"routes"}:
        return False
    entries = body["routes"]
    if not isinstance(entries, list) or len(entries) > 500 or response.status_code != 200:
        return False
    try:
        results = response.json()["results"]
    except (ValueError, KeyError, TypeError):
        return False
    if not isinstance(results, list) or len(results) != len(entries):
        return False
    validator = _route_request_validator(case.operation.schema.raw_schema)
    invalid = [i for i, entry in enumerate(entries) if not validator.is_valid(entry)]
    answered = all(isinstance(results[i], dict) and "error" in results[i] for i in invalid)
    return bool(invalid) and answered


_VALIDATORS = {}


def _route_request_validator(spec):
    """RouteRequest of the loaded spec as a JSON Schema 2020-12 validator, formats checked."""
    key = id(spec)
    if key not in _VALIDATORS:
        schema = {"$ref": "#/components/schemas/RouteRequest", "components": spec["components"]}
        # jsonschema_rs comes with schemathesis (it validates responses with it).
        _VALIDATORS[key] = jsonschema_rs.Draft202012Validator(schema, validate_formats=True)
    return _VALIDATORS[key]
