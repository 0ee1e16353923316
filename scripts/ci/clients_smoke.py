"""Smoke test of the Python client that openapi-python-client generates from openapi.yaml,
against a live server (scripts/ci/clients.sh generates the client and starts the server).

Every operation of the spec is called once through the generated client, as an integrator
would, with request bodies built from the generated models; each answer must have the
expected status and parse into its generated model. A parsed model must also hold the whole
answer: its `to_dict()` equals the JSON the server sent (date-times compared as instants),
and no model of a record (a schema with `properties`) keeps a field in
`additional_properties`, which would be a field the spec does not declare.

The generated client fills in the spec's defaults (`TrainParams.stage1_epochs = 1`, ...) and
sends them: the test checks that the server resolves a request without them to the same
values, and that a route requested with the client's default options is the one requested
without options.
"""

import argparse
import datetime
import json
import sys
import time
import uuid
from pathlib import Path

import attrs
import yaml


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", required=True, help="the server's base URL")
    parser.add_argument("--client", required=True, help="folder holding the routelore_client package")
    parser.add_argument("--spec", default="openapi.yaml")
    parser.add_argument("--examples", default="examples")
    args = parser.parse_args()
    sys.path.insert(0, str(Path(args.client).resolve()))
    smoke = Smoke(args.base, Path(args.spec), Path(args.examples))
    smoke.run()
    missing = sorted(smoke.operations - smoke.called)
    if missing:
        print(f"operations not called: {', '.join(missing)}", file=sys.stderr)
        sys.exit(1)
    print(f"{len(smoke.called)} passed, 0 failed")


class Smoke:
    def __init__(self, base, spec_path, examples):
        from routelore_client import Client

        self.spec_text = spec_path.read_text()
        self.spec = yaml.safe_load(self.spec_text)
        self.schemas = self.spec["components"]["schemas"]
        self.operations = {
            op["operationId"]
            for item in self.spec["paths"].values()
            for op in item.values()
            if isinstance(op, dict) and "operationId" in op
        }
        self.called = set()
        self.examples = examples
        self.client = Client(base_url=base, timeout=60.0, raise_on_unexpected_status=True)

    def call(self, operation, status, model, **kwargs):
        """`operation.sync_detailed(**kwargs)`: checks the status (one, or a tuple of the
        acceptable ones) and the parsed answer; returns the parsed answer."""
        name = operation.__name__.rsplit(".", 1)[-1]
        started = time.monotonic()
        response = operation.sync_detailed(client=self.client, **kwargs)
        ms = (time.monotonic() - started) * 1000
        parsed = response.parsed
        if response.status_code not in (status if isinstance(status, tuple) else (status,)):
            fail(f"{name}: status {response.status_code}, wanted {status}: {response.content[:500]!r}")
        if not isinstance(parsed, model):
            fail(f"{name}: parsed as {type(parsed).__name__}, wanted {model.__name__}")
        if hasattr(parsed, "to_dict"):
            sent = json.loads(response.content)
            diff = difference(normal(parsed.to_dict()), normal(sent), "")
            if diff:
                fail(f"{name}: the parsed {model.__name__} differs from the answer at {diff}")
            self.no_undeclared_fields(parsed, name)
        self.called.add(snake_to_camel(name))
        print(f"ok   {name:20} {response.status_code} {model.__name__:15} {ms:7.1f} ms")
        return parsed

    def no_undeclared_fields(self, value, where):
        """No record model keeps an answer's field that its schema does not declare."""
        if attrs.has(type(value)):
            schema = self.schemas.get(type(value).__name__, {})
            extra = getattr(value, "additional_properties", {})
            if "properties" in schema and extra:
                fail(f"{where}: {type(value).__name__} got undeclared fields {sorted(extra)}")
            for field in attrs.fields(type(value)):
                self.no_undeclared_fields(getattr(value, field.name), where)
            for item in extra.values():
                self.no_undeclared_fields(item, where)
        elif isinstance(value, (list, tuple)):
            for item in value:
                self.no_undeclared_fields(item, where)
        elif isinstance(value, dict):
            for item in value.values():
                self.no_undeclared_fields(item, where)

    def run(self):
        from routelore_client.api.default import (
            activate_model,
            cancel_training_job,
            get_history_route,
            get_model,
            get_training_job,
            healthz,
            history_stats,
            list_history,
            list_models,
            metrics,
            openapi,
            page,
            page_asset,
            readyz,
            route,
            routes,
            score,
            start_training,
            store_history,
        )
        from routelore_client.models import (
            ActivatePolicy,
            BatchError,
            BatchRoute,
            Health,
            HistoryPage,
            HistoryRequest,
            HistoryResponse,
            HistoryRoute,
            HistoryStats,
            Job,
            JobAccepted,
            JobStatus,
            Model,
            ModelList,
            PageAsset,
            Problem,
            Readiness,
            RouteOptions,
            RouteRequest,
            RouteResponse,
            RoutesRequest,
            RoutesResponse,
            ScoreRequest,
            ScoreResponse,
            Station,
            Stop,
            TimeWindow,
            TrainParams,
            TrainRequest,
            TspBudget,
        )

        c = self.call
        c(healthz, 200, Health)
        before = c(readyz, 503, Readiness)
        check(not before.ready and not before.model_loaded, "a fresh server is not ready")
        served = c(openapi, 200, str)
        check(served == self.spec_text, "GET /openapi.yaml serves openapi.yaml")
        check("routelore_" in c(metrics, 200, str), "metrics in the text format")
        check("<html" in c(page, 200, str).lower(), "the page is HTML")
        check(len(c(page_asset, 200, str, asset=PageAsset.APP_JS)) > 0, "app.js")

        history = json.loads((self.examples / "history-request.json").read_text())
        stored = c(store_history, 200, HistoryResponse, body=HistoryRequest.from_dict(history))
        check(stored.stored + stored.unchanged == len(history["route_data"]), "every route stored")
        first = c(list_history, 200, HistoryPage, limit=2, station="DSY1")
        check(len(first.routes) == 2 and isinstance(first.next_cursor, str), "a first page")
        second = c(list_history, 200, HistoryPage, limit=2, station="DSY1", cursor=first.next_cursor)
        check(second.routes[0].route_id > first.routes[-1].route_id, "the next page follows")
        stats = c(history_stats, 200, HistoryStats)
        check(stats.total_routes == len(history["route_data"]), "stats count the routes")
        stored_route = c(get_history_route, 200, HistoryRoute, route_id=first.routes[0].route_id)
        check(stored_route.actual_sequence[0] == stored_route.request.station.id, "station first")

        # A training job posted with the client's models, its parameters among them.
        params = TrainParams(budget=TspBudget(iterations=50), validation=None)
        key = str(uuid.uuid4())
        body = TrainRequest(stations=["DSY1"], params=params, activate=ActivatePolicy.ALWAYS)
        accepted = c(start_training, 202, JobAccepted, body=body, idempotency_key=key)
        job = self.wait(get_training_job, accepted.job_id, Job)
        check(job.status == JobStatus.SUCCEEDED, f"the job succeeded: {job.error}")
        self.defaults_resolved(job.request)

        # A long job, cancelled: at once when still queued (200), else requested (202).
        long = TrainParams.from_dict({"budget": {"iterations": 100000}, "stage2_epochs": 100})
        accepted = c(start_training, 202, JobAccepted, body=TrainRequest(params=long))
        cancelled = c(cancel_training_job, (200, 202), Job, id=accepted.job_id)
        check(
            cancelled.status == JobStatus.CANCELLED or cancelled.cancel_requested,
            f"cancelled: {cancelled.status}",
        )

        models = c(list_models, 200, ModelList)
        check(models.active_version == job.model_version, "the job's model is active")
        model = c(get_model, 200, Model, version=job.model_version)
        check(model.job_id == job.job_id, "the model names its job")
        activated = c(activate_model, 200, Model, version=job.model_version)
        check(activated.active, "activated")
        after = c(readyz, 200, Readiness)
        check(after.ready and after.serving_version == job.model_version, "ready with the model")

        # A route built from the client's models: stations, stops, windows and options.
        raw = json.loads((self.examples / "route-request.json").read_text())
        departure = datetime.datetime(2018, 7, 27, 15, 0, tzinfo=datetime.timezone.utc)
        stops = [
            Stop(
                id=s["id"],
                lat=s["lat"],
                lng=s["lng"],
                zone_id=s.get("zone_id"),
                service_time_s=30.0,
                time_window=TimeWindow(start=departure, end=departure + datetime.timedelta(hours=8)),
            )
            for s in raw["stops"]
        ]
        station = Station(**raw["station"])
        request = RouteRequest(
            station=station, stops=stops, departure_time=departure, options=RouteOptions()
        )
        routed = c(route, 200, RouteResponse, body=request)
        check(len(routed.schedule) == len(stops) + 2, "a schedule entry per node and the return")
        check(isinstance(routed.schedule[1].arrival, datetime.datetime), "RFC 3339 times")
        # The client's default options are the server's: the same route as without options.
        bare = self.client.get_httpx_client().post("/route", json=without(request.to_dict(), "options"))
        check(bare.status_code == 200, f"a route without options: {bare.text[:300]}")
        check(bare.json()["sequence"] == routed.sequence, "default options give the same route")

        # The stored route, as GET /history/{route_id} gives it, is a ready POST /route body.
        c(route, 200, RouteResponse, body=stored_route.request)

        bad = RouteRequest.from_dict({**raw, "stops": [{**raw["stops"][0], "lat": 91.0}]})
        batch = c(routes, 200, RoutesResponse, body=RoutesRequest(routes=[request, bad]))
        kinds = [type(r) for r in batch.results]
        check(kinds == [BatchRoute, BatchError], f"one route, one error: {kinds}")
        check(batch.results[1].error.field == "routes[1].stops[0].lat", "the error names the field")

        problem = c(route, 422, Problem, body=bad)
        check(problem.field == "stops[0].lat", f"the 422 names the field: {problem.field}")

        scores = json.loads((self.examples / "score-request.json").read_text())
        scored = c(score, 200, ScoreResponse, body=ScoreRequest.from_dict(scores))
        check(isinstance(scored.mean, float), "a mean score")

    def wait(self, operation, job_id, model):
        deadline = time.monotonic() + 120
        while True:
            response = operation.sync_detailed(job_id, client=self.client)
            job = response.parsed
            if response.status_code != 200 or not isinstance(job, model):
                fail(f"polling {job_id}: {response.status_code} {response.content[:300]!r}")
            if job.status.value in ("succeeded", "failed", "cancelled"):
                # The final answer goes through the same checks as every other.
                return self.call(operation, 200, model, id=job_id)
            if time.monotonic() > deadline:
                fail(f"job {job_id} still {job.status.value} after 120 s")
            time.sleep(0.3)

    def defaults_resolved(self, resolved):
        """The spec's TrainParams defaults (which the client sends) are the server's own:
        a job posted without them resolves to the same values."""
        given = {"budget": {"iterations": 50}, "validation": None}
        response = self.client.get_httpx_client().post(
            "/train", json={"stations": ["DSY1"], "activate": "never", "params": given}
        )
        check(response.status_code == 202, f"raw POST /train: {response.text[:300]}")
        job_id = response.json()["job_id"]
        bare = self.client.get_httpx_client().get(f"/train/{job_id}").json()["request"]["params"]
        properties = self.schemas["TrainParams"]["properties"]
        for name, schema in properties.items():
            if "default" in schema and name not in given:
                check(
                    bare.get(name) == schema["default"],
                    f"TrainParams.{name}: the spec's default {schema['default']!r}, "
                    f"the server's {bare.get(name)!r}",
                )
        check(resolved.params.budget.iterations == 50, "the job ran with the client's params")
        self.client.get_httpx_client().delete(f"/train/{job_id}")


def snake_to_camel(name):
    head, *rest = name.split("_")
    return head + "".join(part.title() for part in rest)


def without(body, key):
    return {k: v for k, v in body.items() if k != key}


def normal(value):
    """JSON with RFC 3339 date-times as instants (the client writes `+00:00` for `Z`)."""
    if isinstance(value, dict):
        return {k: normal(v) for k, v in value.items()}
    if isinstance(value, list):
        return [normal(v) for v in value]
    if isinstance(value, str) and len(value) >= 20 and value[10:11] in ("T", "t"):
        try:
            return datetime.datetime.fromisoformat(value)
        except ValueError:
            return value
    return value


def difference(a, b, path):
    """The first path where `a` and `b` differ, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if key not in a or key not in b:
                return f"{path}.{key} ({'missing in the model' if key not in a else 'not sent'})"
            found = difference(a[key], b[key], f"{path}.{key}")
            if found:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{path} (length {len(a)} vs {len(b)})"
        for i, (x, y) in enumerate(zip(a, b)):
            found = difference(x, y, f"{path}[{i}]")
            if found:
                return found
        return None
    return None if a == b else f"{path} ({a!r} vs {b!r})"


def check(condition, what):
    if not condition:
        fail(what)


def fail(message):
    print(f"FAIL {message}", file=sys.stderr)
    sys.exit(1)


if __name__ == "__main__":
    main()
