#!/usr/bin/env python3
"""Admission under bursts with hang-ups: `POST /route` beyond solve slots + queue.

For each binary given, starts `routelore serve --demo` on a fresh SQLite file with
`--max-concurrent-solves 2 --max-waiting-solves 2` (4 places), then runs rounds of a burst
of concurrent clients, some of which hang up 150 ms after sending (as a client time-out
under overload does), each request a slow solve (`iterations` 1,000,000 capped by
`time_budget_ms`). Reports per round: 503s and their latency, admitted requests and their
p50/p99, and after the hang-up rounds a burst of exactly 4 clients, which a server whose
queue is back to full size admits entirely. Stdlib only; loopback only; bounded.

    python3 scripts/bench/bench_admission.py target/release/routelore [/path/to/older/routelore]
"""

import http.client
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time

SLOTS, QUEUE = 2, 2
BUDGET_MS = 300
ROUNDS = 3
BURST = 10
HANG_UPS = 3
REQUEST_FILE = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "demo-route-request.json")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def body():
    with open(REQUEST_FILE) as f:
        request = json.load(f)
    request["options"] = {"iterations": 1_000_000, "time_budget_ms": BUDGET_MS, "seed": 0}
    return json.dumps(request).encode()


def post(port, payload, results, lock):
    started = time.monotonic()
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    try:
        conn.request("POST", "/route", payload, {"content-type": "application/json"})
        status = conn.getresponse().status
    except OSError as err:
        status = f"error {err}"
    finally:
        conn.close()
    with lock:
        results.append((status, time.monotonic() - started))


def hang_up(port, payload):
    """Sends a whole request, then closes the socket before any answer."""
    with socket.create_connection(("127.0.0.1", port)) as s:
        head = (
            f"POST /route HTTP/1.1\r\nhost: 127.0.0.1\r\ncontent-type: application/json\r\n"
            f"content-length: {len(payload)}\r\n\r\n"
        ).encode()
        s.sendall(head + payload)
        time.sleep(0.15)


def burst(port, payload, clients, hang_ups):
    results, lock = [], threading.Lock()
    threads = [threading.Thread(target=hang_up, args=(port, payload)) for _ in range(hang_ups)]
    threads += [
        threading.Thread(target=post, args=(port, payload, results, lock)) for _ in range(clients)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return results


def pct(values, q):
    if not values:
        return float("nan")
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))]


def gauges(port):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    conn.request("GET", "/metrics")
    text = conn.getresponse().read().decode()
    conn.close()
    out = {}
    for line in text.splitlines():
        for name in ("routelore_solve_queue_depth", "routelore_solves_waiting",
                     "routelore_solves_abandoned_total"):
            if line.startswith(name + " ") or line.startswith(name + "{"):
                out[name] = float(line.rsplit(" ", 1)[1])
    return out


def ready(port, deadline):
    while time.monotonic() < deadline:
        try:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=2)
            conn.request("GET", "/readyz")
            if conn.getresponse().status == 200:
                return True
        except OSError:
            pass
        time.sleep(0.2)
    return False


def run(binary):
    port = free_port()
    with tempfile.TemporaryDirectory() as tmp:
        server = subprocess.Popen(
            [binary, "serve", "--demo", "--bind", f"127.0.0.1:{port}",
             "--database-url", f"sqlite://{tmp}/admission.db",
             "--max-concurrent-solves", str(SLOTS), "--max-waiting-solves", str(QUEUE)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp)
        try:
            if not ready(port, time.monotonic() + 120):
                print(f"{binary}: not ready in 120 s")
                return
            payload = body()
            print(f"\n{binary} (load {os.getloadavg()[0]:.1f})")
            print("| round | clients (+ hang-ups) | 503 | 503 latency p50 / max ms | admitted | admitted p50 / p99 ms | gauges after |")
            print("| --- | --- | --- | --- | --- | --- | --- |")
            for r in range(1, ROUNDS + 2):
                last = r == ROUNDS + 1
                clients, hangs = (SLOTS + QUEUE, 0) if last else (BURST - HANG_UPS, HANG_UPS)
                results = burst(port, payload, clients, hangs)
                time.sleep(1.0)  # let hung-up solves end
                refused = [t * 1e3 for s, t in results if s == 503]
                admitted = [t * 1e3 for s, t in results if s == 200]
                other = [s for s, _ in results if s not in (200, 503)]
                name = f"{r} (exactly slots + queue)" if last else str(r)
                print(f"| {name} | {clients} (+{hangs}) | {len(refused)} | "
                      f"{pct(refused, 0.5):.0f} / {max(refused, default=float('nan')):.0f} | "
                      f"{len(admitted)}{' (other: ' + str(other) + ')' if other else ''} | "
                      f"{pct(admitted, 0.5):.0f} / {pct(admitted, 0.99):.0f} | {gauges(port)} |")
        finally:
            server.terminate()
            try:
                server.wait(timeout=30)
            except subprocess.TimeoutExpired:
                server.kill()


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        sys.exit(2)
    for binary in sys.argv[1:]:
        run(os.path.abspath(binary))


if __name__ == "__main__":
    main()
