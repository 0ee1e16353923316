#!/usr/bin/env python3
"""Replicas benchmark (issue 12), on this machine's PostgreSQL, real LMRRC routes.

1. Wall time of a default training job (POST /train {}: default parameters, holdout 0.2)
   over three stations (DLA3, DSE2, DBO1 by default), from the POST to `succeeded`:
   once on one replica with one training thread, once on two replicas with one each
   (each on a fresh database holding the same history), in the same run. The speed-up is
   the ratio; the ideal is 2x, less what the largest station and the planning take.
   Also checks that both jobs stored byte-identical model artifacts (md5 via psql).
2. Propagation delay over N activations (default 20) alternating between two model
   versions and between the replicas: from just before `POST /models/{v}/activate` on one
   replica to the first `GET /readyz` of the other showing `serving_version` v (polled as
   fast as it answers). A third replica with `--model-notifications false` (the periodic
   check, `--model-check-ms` 1000, alone) is measured on the same activations.

  cargo build --release && python3 scripts/bench/bench_replicas.py [--bin target/release/routelore]

Standard library only; needs psql for the databases and the artifact check.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
import uuid


def load() -> str:
    with open("/proc/loadavg") as f:
        return "load average " + " ".join(f.read().split()[:3])


def free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def call(base: str, method: str, path: str, body: bytes | None = None) -> tuple[int, dict]:
    request = urllib.request.Request(base + path, data=body, method=method)
    if body is not None:
        request.add_header("content-type", "application/json")
    try:
        with urllib.request.urlopen(request, timeout=600) as r:
            return r.status, json.loads(r.read() or b"{}")
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read() or b"{}")


def psql(url: str, sql: str) -> str:
    out = subprocess.run(["psql", url, "-qtAc", sql], check=True, capture_output=True, text=True)
    return out.stdout.strip()


class Replica:
    def __init__(self, bin_path: str, url: str, name: str, logs: str, flags: list[str]):
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.name = name
        self.log = open(os.path.join(logs, f"{name}.log"), "w")
        self.proc = subprocess.Popen(
            [bin_path, "serve", "--bind", f"127.0.0.1:{self.port}", "--database-url", url,
             "--replica-id", name, "--training-workers", "1", *flags],
            stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 60
        while True:
            try:
                if call(self.base, "GET", "/healthz")[0] == 200:
                    break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise SystemExit(f"{name} did not start")
            time.sleep(0.05)

    def stop(self):
        self.proc.terminate()
        self.proc.wait(timeout=60)
        self.log.close()


def history_chunks(data: str, stations: set[str]) -> list[bytes]:
    routes = json.load(open(os.path.join(data, "route_data.json")))
    actual = json.load(open(os.path.join(data, "actual_sequences.json")))
    with gzip.open(os.path.join(data, "travel_times.json.gz"), "rt") as f:
        travel = json.load(f)
    ids = sorted(r for r in routes if routes[r]["station_code"] in stations and r in actual)
    chunks = []
    for i in range(0, len(ids), 40):
        chunk = ids[i:i + 40]
        chunks.append(json.dumps({
            "route_data": {r: routes[r] for r in chunk},
            "actual_sequences": {r: actual[r] for r in chunk},
            "travel_times": {r: travel[r] for r in chunk if r in travel},
        }).encode())
    print(f"{len(ids)} history routes of {sorted(stations)} in {len(chunks)} chunks", flush=True)
    return chunks


def train(poster: Replica, watcher: Replica, body: dict) -> tuple[float, dict]:
    started = time.monotonic()
    status, job = call(poster.base, "POST", "/train", json.dumps(body).encode())
    assert status == 202, job
    path = f"/train/{job['job_id']}"
    while True:
        _, job = call(watcher.base, "GET", path)
        if job["status"] not in ("queued", "running"):
            break
        time.sleep(0.05)
    took = time.monotonic() - started
    assert job["status"] == "succeeded", job
    return took, job


def serving_after(replica: Replica, version: int, since: float) -> float:
    while True:
        _, ready = call(replica.base, "GET", "/readyz")
        if ready.get("serving_version") == version:
            return time.monotonic() - since
        if time.monotonic() - since > 30:
            raise SystemExit(f"{replica.name} never served v{version}: {ready}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--bin", default="target/release/routelore")
    parser.add_argument("--admin-url", default=os.environ.get(
        "ROUTELORE_TEST_POSTGRES_URL", "postgres://postgres@127.0.0.1:5432/test"))
    parser.add_argument("--data", default="../shared/data/lmrrc")
    parser.add_argument("--stations", default="DLA3,DSE2,DBO1")
    parser.add_argument("--activations", type=int, default=20)
    args = parser.parse_args()
    logs = tempfile.mkdtemp(prefix="bench-replicas-")
    chunks = history_chunks(args.data, set(args.stations.split(",")))
    base_url = args.admin_url.rsplit("/", 1)[0]
    names = [f"routelore_bench_{uuid.uuid4().hex[:12]}" for _ in range(2)]
    for name in names:
        psql(args.admin_url, f"CREATE DATABASE {name}")
    urls = [f"{base_url}/{name}" for name in names]
    replicas: list[Replica] = []
    try:
        # 1. One replica, then two, on databases of their own with the same history.
        results = {}
        for label, url, count in (("one replica", urls[0], 1), ("two replicas", urls[1], 2)):
            group = [Replica(args.bin, url, f"{label.split()[0]}-{k}", logs, []) for k in range(count)]
            replicas += group
            for chunk in chunks:
                status, body = call(group[0].base, "POST", "/history", chunk)
                assert status == 200, body
            print(f"== {label}: POST /train {{}} ({load()})", flush=True)
            took, job = train(group[0], group[-1], {})
            by = {s["code"]: s["replica"] for s in job["stations"]}
            print(f"   {took:.1f} s wall, stations on {by}, model v{job['model_version']} ({load()})",
                  flush=True)
            results[label] = (took, job)
            if count == 1:
                for r in group:
                    r.stop()
                    replicas.remove(r)
        one, two = results["one replica"][0], results["two replicas"][0]
        print(f"speed-up {one / two:.2f}x (ideal 2x): {one:.1f} s on one replica, {two:.1f} s on two")
        md5 = [psql(url, f"SELECT md5(artifact) FROM models WHERE version = "
                         f"{results[label][1]['model_version']}")
               for url, label in zip(urls, ("one replica", "two replicas"))]
        print(f"artifacts: {md5[0]} / {md5[1]}: {'identical' if md5[0] == md5[1] else 'DIFFERENT'}")

        # 2. Propagation: the two replicas of the shared database, plus one not listening.
        a, b = replicas
        c = Replica(args.bin, urls[1], "check-only", logs, ["--model-notifications", "false"])
        replicas.append(c)
        v1 = results["two replicas"][1]["model_version"]
        _, job = train(a, a, {"activate": "never", "params": {"validation": None,
                                                               "budget": {"iterations": 20}}})
        v2 = job["model_version"]
        notified, checked = [], []
        for k in range(args.activations):
            version = (v2, v1)[k % 2]
            on, other = (a, b) if k % 2 == 0 else (b, a)
            since = time.monotonic()
            status, body = call(on.base, "POST", f"/models/{version}/activate", b"{}")
            assert status == 200, body
            notified.append(serving_after(other, version, since))
            checked.append(serving_after(c, version, since))
            time.sleep(0.2)

        def summary(xs: list[float]) -> str:
            ms = sorted(x * 1000 for x in xs)
            return f"p50 {statistics.median(ms):.1f} ms, max {ms[-1]:.1f} ms (n={len(ms)})"

        print(f"propagation, notified replica:   {summary(notified)}")
        print(f"propagation, check-only replica: {summary(checked)} (--model-check-ms 1000)")
        print(load())
    finally:
        for r in replicas:
            r.stop()
        for name in names:
            psql(args.admin_url, f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")
    print(f"logs in {logs}", file=sys.stderr)


if __name__ == "__main__":
    main()
