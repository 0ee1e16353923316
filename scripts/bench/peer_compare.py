#!/usr/bin/env python3
"""routelore's TSP solver against OR-Tools guided local search on real LMRRC matrices,
in one run, as Markdown (cost ratios and time ratios, ours / OR-Tools).

1. scripts/bench/lmrrc_to_atsp.py writes the 20 matrices to DIR as ATSP files (centiseconds);
2. `routelore tsp-bench DIR --budget-ms 10,100 --json` solves them on one thread;
3. scripts/bench/ortools_peer.py solves the same files at 1 s and 30 s;
4. the table: per instance, then mean / geometric mean / max cost ratio per pair.

usage: scripts/bench/peer_compare.py [--dir target/lmrrc_atsp] [--bin target/release/routelore]
                               [--budget-ms 10,100] [--or-time-limit-s 1,30]
"""
import argparse
import json
import math
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def json_lines(cmd):
    print("$ " + " ".join(cmd), file=sys.stderr, flush=True)
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def by_instance(rows, key):
    table = {}
    for r in rows:
        table.setdefault(r["instance"], {})[r[key]] = r
    return table


def geomean(xs):
    return math.exp(sum(math.log(x) for x in xs) / len(xs))


def label_ms(ms):
    return f"{ms} ms"


def label_s(s):
    return f"{s:g} s"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", default="target/lmrrc_atsp")
    ap.add_argument("--bin", default="target/release/routelore")
    ap.add_argument("--budget-ms", default="10,100")
    ap.add_argument("--or-time-limit-s", default="1,30")
    ap.add_argument("--seed", default="0")
    args = ap.parse_args()

    subprocess.run([sys.executable, os.path.join(HERE, "lmrrc_to_atsp.py"), args.dir],
                   check=True, stdout=subprocess.DEVNULL)
    ours = by_instance(json_lines([args.bin, "tsp-bench", args.dir, "--budget-ms",
                                   args.budget_ms, "--seed", args.seed, "--json"]),
                       "budget_ms")
    peer = by_instance(json_lines([sys.executable, os.path.join(HERE, "ortools_peer.py"),
                                   args.dir, "--time-limit-s", args.or_time_limit_s]),
                       "time_limit_s")
    budgets = [int(b) for b in args.budget_ms.split(",")]
    limits = [float(t) for t in args.or_time_limit_s.split(",")]
    pairs = [(b, t) for t in limits for b in budgets]
    names = sorted(ours)

    head = (["instance", "n"] + [f"ours {label_ms(b)}" for b in budgets]
            + [f"OR {label_s(t)}" for t in limits]
            + [f"{label_ms(b)} / OR {label_s(t)}" for b, t in pairs])
    print("| " + " | ".join(head) + " |")
    print("| --- |" + " ---: |" * (len(head) - 1))
    for name in names:
        cells = [name, str(ours[name][budgets[0]]["n"])]
        cells += [f"{ours[name][b]['cost']:.0f}" for b in budgets]
        cells += [f"{peer[name][t]['cost']:.0f}" for t in limits]
        cells += [f"{ours[name][b]['cost'] / peer[name][t]['cost']:.4f}" for b, t in pairs]
        print("| " + " | ".join(cells) + " |")

    print("\n| ours | OR-Tools | mean cost ratio | geomean | min | max | ours better / equal / worse"
          " | mean ms ours | mean ms OR | time ratio |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for b, t in pairs:
        ratios = [ours[n][b]["cost"] / peer[n][t]["cost"] for n in names]
        better = sum(r < 1 for r in ratios)
        equal = sum(r == 1 for r in ratios)
        ms_ours = sum(ours[n][b]["ms"] for n in names) / len(names)
        ms_peer = sum(peer[n][t]["ms"] for n in names) / len(names)
        print(f"| {label_ms(b)} | {label_s(t)} | {sum(ratios) / len(ratios):.4f} | "
              f"{geomean(ratios):.4f} | {min(ratios):.4f} | {max(ratios):.4f} | "
              f"{better} / {equal} / {len(ratios) - better - equal} | {ms_ours:.1f} | "
              f"{ms_peer:.1f} | {ms_ours / ms_peer:.4f} |")


if __name__ == "__main__":
    main()
