#!/usr/bin/env python3
"""Peak memory of `routelore serve` for near-limit POST /history uploads (BENCHMARKS.md,
"POST /history memory").

Builds one body from the real LMRRC routes (../shared/data/lmrrc: route_data.json,
actual_sequences.json, travel_times.json.gz, package_data.json.gz), taking routes with
travel times in file order until the body is about --target-mib, then for each
--uploads count starts a fresh server on a new SQLite file, sends that many copies of
the body at once and reads the server's peak RSS (VmHWM) and current RSS (VmRSS) from
/proc/<pid>/status after the uploads, and again --settle-s seconds later.

    python3 scripts/bench/history_memory.py --binary target/release/routelore --uploads 1 3
    python3 scripts/bench/history_memory.py --binary /tmp/routelore-base --uploads 1 3 \\
        --flag=--max-concurrent-uploads=3

Standard library only.
"""

import argparse
import gzip
import http.client
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time

DEFAULT_DATA = os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "data", "lmrrc")


def load(data, name):
    path = os.path.join(data, name)
    if os.path.exists(path):
        with open(path, "rb") as f:
            return json.load(f)
    with gzip.open(path + ".gz", "rb") as f:
        return json.load(f)


def build_body(data, target_bytes):
    """The challenge's four files for the first routes (with travel times) that fit."""
    route_data = load(data, "route_data.json")
    actual = load(data, "actual_sequences.json")
    travel = load(data, "travel_times.json")
    packages = load(data, "package_data.json")
    parts = {"route_data": {}, "actual_sequences": {}, "travel_times": {}, "package_data": {}}
    size = 80  # the braces and the four keys
    for route_id, entry in route_data.items():
        if route_id not in travel or route_id not in actual:
            continue
        pieces = {
            "route_data": entry,
            "actual_sequences": actual[route_id],
            "travel_times": travel[route_id],
        }
        if route_id in packages:
            pieces["package_data"] = packages[route_id]
        grow = sum(len(json.dumps(v)) + len(route_id) + 4 for v in pieces.values())
        if size + grow > target_bytes:
            break
        for key, value in pieces.items():
            parts[key][route_id] = value
        size += grow
    body = json.dumps(parts).encode()
    return body, len(parts["route_data"])


def status(pid):
    with open(f"/proc/{pid}/status") as f:
        text = f.read()
    kib = lambda key: int(re.search(rf"^{key}:\s+(\d+) kB", text, re.M).group(1))
    return kib("VmHWM"), kib("VmRSS")


def post(port, body, results, i):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=600)
    started = time.monotonic()
    try:
        conn.request("POST", "/history", body=body, headers={"content-type": "application/json"})
    except OSError as err:
        # A refused upload (503 past the upload limit) is answered before its body is
        # read, and the connection closed: the rest of the body cannot be sent.
        try:
            response = conn.getresponse()
        except (OSError, http.client.HTTPException):
            results[i] = ("closed", time.monotonic() - started, str(err).encode())
            return
    else:
        response = conn.getresponse()
    text = response.read()
    retry = response.getheader("retry-after")
    note = f"(Retry-After: {retry}) ".encode() if retry else b""
    results[i] = (response.status, time.monotonic() - started, note + text[:200])


def run(binary, flags, body, uploads, settle_s):
    with tempfile.TemporaryDirectory() as tmp:
        db = os.path.join(tmp, "x.db")
        log = open(os.path.join(tmp, "log"), "w+")
        server = subprocess.Popen(
            [binary, "serve", "--bind", "127.0.0.1:0", "--database-url", f"sqlite://{db}", *flags],
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        try:
            port = None
            deadline = time.monotonic() + 60
            while port is None and time.monotonic() < deadline:
                time.sleep(0.2)
                log.seek(0)
                m = re.search(r"127\.0\.0\.1:(\d+)", log.read())
                port = int(m.group(1)) if m else None
            if port is None:
                raise SystemExit("the server did not say its port")
            idle_hwm, _ = status(server.pid)
            results = [None] * uploads
            threads = [threading.Thread(target=post, args=(port, body, results, i)) for i in range(uploads)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            hwm, rss = status(server.pid)
            time.sleep(settle_s)
            _, rss_later = status(server.pid)
            return {
                "uploads": uploads,
                "idle_hwm_mib": idle_hwm / 1024,
                "peak_mib": hwm / 1024,
                "rss_after_mib": rss / 1024,
                "rss_later_mib": rss_later / 1024,
                "responses": [(s, round(t, 2), txt.decode(errors="replace")) for s, t, txt in results],
            }
        finally:
            server.terminate()
            server.wait()


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--binary", required=True)
    parser.add_argument("--data", default=DEFAULT_DATA)
    parser.add_argument("--target-mib", type=float, default=60.0)
    parser.add_argument("--uploads", type=int, nargs="+", default=[1, 3])
    parser.add_argument("--settle-s", type=float, default=30.0)
    parser.add_argument("--flag", action="append", default=[], help="extra serve flag, e.g. --flag=--max-concurrent-uploads=3")
    args = parser.parse_args()
    body, routes = build_body(args.data, int(args.target_mib * 1024 * 1024))
    body_mib = len(body) / 1024 / 1024
    print(f"body: {routes} routes, {len(body)} bytes ({body_mib:.1f} MiB)", flush=True)
    with open("/proc/loadavg") as f:
        print(f"load average before: {f.read().strip()}", flush=True)
    for uploads in args.uploads:
        r = run(args.binary, args.flag, body, uploads, args.settle_s)
        with open("/proc/loadavg") as f:
            load_avg = f.read().split()[:3]
        print(
            f"uploads={uploads}: peak RSS {r['peak_mib']:.0f} MiB ({r['peak_mib'] / body_mib:.1f}x body;"
            f" idle {r['idle_hwm_mib']:.0f} MiB), RSS after {r['rss_after_mib']:.0f} MiB,"
            f" {args.settle_s:.0f} s later {r['rss_later_mib']:.0f} MiB; load {' '.join(load_avg)}",
            flush=True,
        )
        for status_code, seconds, text in r["responses"]:
            print(f"  {status_code} in {seconds} s: {text[:120]}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
