#!/usr/bin/env python3
"""Two studies' failure avoidance and attention transfer with 95 % confidence intervals.

  bench/study/compare_metrics.py A/report.json B/report.json

For each metric: A's and B's proportion with Wilson's score interval, and the difference A - B
with Newcombe's hybrid score interval (method 10); then how many episodes (by id) had the same
outcome in both. Used to compare a lockstep study with a real-time study of the same seed
(docs/results.md, "Lockstep against real time").
"""
import json
import math
import sys


def wilson(k, n, z=1.96):
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def newcombe(k1, n1, k2, n2):
    l1, u1 = wilson(k1, n1)
    l2, u2 = wilson(k2, n2)
    d = k1 / n1 - k2 / n2
    return d - math.sqrt((k1 / n1 - l1) ** 2 + (u2 - k2 / n2) ** 2), \
        d + math.sqrt((u1 - k1 / n1) ** 2 + (k2 / n2 - l2) ** 2)


def counts(report, key):
    eps = report["episodes"]
    if key == "success":
        return sum(bool(e["success"]) for e in eps), len(eps)
    v = [e["attention_transferred"] for e in eps if e.get("attention_transferred") is not None]
    return sum(bool(x) for x in v), len(v)


def main():
    if len(sys.argv) != 3 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(sys.argv) == 2 else 2
    try:
        a, b = (json.load(open(p)) for p in sys.argv[1:3])
    except (OSError, ValueError) as e:
        print(f"compare_metrics: {e}", file=sys.stderr)
        return 2
    for key, name in (("success", "failure avoidance"), ("attention", "attention transfer")):
        k1, n1 = counts(a, key)
        k2, n2 = counts(b, key)
        if n1 == 0 or n2 == 0:
            print(f"{name}: no episodes to compare")
            continue
        l1, u1 = wilson(k1, n1)
        l2, u2 = wilson(k2, n2)
        dl, du = newcombe(k1, n1, k2, n2)
        print(f"{name}: A {k1}/{n1} = {k1 / n1:.3f} [{l1:.3f}, {u1:.3f}]; "
              f"B {k2}/{n2} = {k2 / n2:.3f} [{l2:.3f}, {u2:.3f}]; "
              f"A-B {k1 / n1 - k2 / n2:+.3f} [{dl:+.3f}, {du:+.3f}]")
    by_id = {e["episode_id"]: e for e in b["episodes"]}
    both = [e for e in a["episodes"] if e["episode_id"] in by_id]
    same = sum(1 for e in both if e["success"] == by_id[e["episode_id"]]["success"])
    print(f"episodes with the same outcome: {same} of {len(both)} in both")
    return 0


if __name__ == "__main__":
    sys.exit(main())
