#!/usr/bin/env python3
"""An independent, plain-Python transcription of SCORE.md (the LMRRC route score).

It follows the structure of the challenge's published scoring code (normalize_matrix,
seq_dev, erp_per_edit, score), with the memoised recursion replaced by the same recurrence
evaluated bottom-up over suffixes, so that 200-stop routes need neither deep recursion nor
quadratic tuple copies. Used to check routelore's Rust implementation, never by it.

  score_reference.py score --actual A.json --proposed P.json --travel-times T.json[.gz]
                           [--invalid-scores I.json]
      prints {route: score or null} for the routes of A that have travel times
      (an invalid proposal gets its invalid score, or null without one).
  score_reference.py random-proposals --actual A.json --travel-times T.json[.gz] --seed S
      prints proposed_sequences.json: a uniformly random stop order per route, station first.
  score_reference.py compare --rust R.json --reference P.json
      compares `routelore score --json` output R with this script's output P: prints the
      number of routes and the largest absolute difference; exits 1 when routes differ.
"""

import argparse
import gzip
import json
import math
import random
import sys

GAP = 1000


def load(path):
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        return json.load(f)


def route2list(positions):
    """Stop ids in order of position, station first, station appended again at the end."""
    order = sorted(positions, key=lambda stop: positions[stop])
    return order + [order[0]]


def normalize_matrix(mat):
    times = [mat[o][d] for o in mat for d in mat[o]]
    mean = sum(times) / len(times)
    std = math.sqrt(sum((x - mean) ** 2 for x in times) / len(times))
    if std == 0:
        return {o: {d: 0.0 for d in mat[o]} for o in mat}
    z = {o: {d: (mat[o][d] - mean) / std for d in mat[o]} for o in mat}
    low = min(v for o in z for v in z[o].values())
    return {o: {d: z[o][d] - low for d in z[o]} for o in z}


def seq_dev(actual, sub):
    actual = actual[1:-1]
    sub = sub[1:-1]
    n = len(actual)
    if n <= 1:
        return 0.0
    where = {stop: k for k, stop in enumerate(actual)}
    comp = [where[stop] for stop in sub]
    total = sum(abs(comp[k] - comp[k - 1]) - 1 for k in range(1, len(comp)))
    return (2 * total) / (n * (n - 1))


def erp_per_edit_helper(actual, sub, matrix, g=GAP):
    """(ERP, edit count) of the full sequences; D[i][j] aligns actual[i:] with sub[j:]."""
    la, lb = len(actual), len(sub)
    below = [(g * (lb - j), lb - j) for j in range(lb + 1)]
    for i in range(la - 1, -1, -1):
        row = [None] * (lb + 1)
        row[lb] = (g * (la - i), la - i)
        head_actual = actual[i]
        for j in range(lb - 1, -1, -1):
            head_sub = sub[j]
            score1, count1 = below[j + 1]
            score2, count2 = below[j]
            score3, count3 = row[j + 1]
            option_1 = score1 + matrix[head_actual][head_sub]
            option_2 = score2 + g
            option_3 = score3 + g
            d = min(option_1, option_2, option_3)
            if d == option_1:
                count = count1 if head_actual == head_sub else count1 + 1
            elif d == option_2:
                count = count2 + 1
            else:
                count = count3 + 1
            row[j] = (d, count)
        below = row
    return below[0]


def erp_per_edit(actual, sub, matrix, g=GAP):
    total, count = erp_per_edit_helper(actual, sub, matrix, g)
    return 0 if count == 0 else total / count


def score(actual, sub, cost_mat, g=GAP):
    deviation = seq_dev(actual, sub)
    if deviation == 0:
        return 0.0
    return deviation * erp_per_edit(actual, sub, normalize_matrix(cost_mat), g)


def is_valid(actual_positions, proposed_positions):
    if proposed_positions is None:
        return False
    actual = route2list(actual_positions)
    if not proposed_positions:
        return False
    sub = route2list(proposed_positions)
    if sorted(sub[:-1]) != sorted(actual[:-1]) or len(set(proposed_positions.values())) != len(proposed_positions):
        return False
    return sub[0] == actual[0]


def score_command(args):
    actual = load(args.actual)
    proposed = load(args.proposed)
    times = load(args.travel_times)
    invalid = load(args.invalid_scores) if args.invalid_scores else {}
    out = {}
    for route in sorted(actual):
        if route not in times:
            continue
        a = actual[route]["actual"]
        p = proposed.get(route, {}).get("proposed")
        if is_valid(a, p):
            out[route] = score(route2list(a), route2list(p), times[route])
        else:
            out[route] = invalid.get(route)
    json.dump(out, sys.stdout, indent=0, sort_keys=True)
    print()


def random_command(args):
    actual = load(args.actual)
    times = load(args.travel_times)
    rng = random.Random(args.seed)
    out = {}
    for route in sorted(actual):
        if route not in times:
            continue
        order = route2list(actual[route]["actual"])[:-1]
        stops = order[1:]
        rng.shuffle(stops)
        out[route] = {"proposed": {stop: k for k, stop in enumerate([order[0]] + stops)}}
    json.dump(out, sys.stdout, sort_keys=True)
    print()


def compare_command(args):
    rust = load(args.rust)["routes"]
    reference = load(args.reference)
    if set(rust) != set(reference):
        print(f"route sets differ: {len(rust)} vs {len(reference)}")
        sys.exit(1)
    diff = max(abs(rust[r]["score"] - reference[r]) for r in reference if reference[r] is not None)
    print(json.dumps({"routes": len(reference), "max_abs_diff": diff}))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    s = commands.add_parser("score")
    s.add_argument("--actual", required=True)
    s.add_argument("--proposed", required=True)
    s.add_argument("--travel-times", required=True)
    s.add_argument("--invalid-scores")
    s.set_defaults(run=score_command)
    r = commands.add_parser("random-proposals")
    r.add_argument("--actual", required=True)
    r.add_argument("--travel-times", required=True)
    r.add_argument("--seed", type=int, required=True)
    r.set_defaults(run=random_command)
    c = commands.add_parser("compare")
    c.add_argument("--rust", required=True)
    c.add_argument("--reference", required=True)
    c.set_defaults(run=compare_command)
    args = parser.parse_args()
    args.run(args)


if __name__ == "__main__":
    main()
