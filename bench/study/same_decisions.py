#!/usr/bin/env python3
"""Compares the decisions of two studies' report.json, episode by episode.

    bench/study/same_decisions.py A/report.json B/report.json

For each episode (by episode_id): the reminder, the correction, the attention peak cell, the
alert's sim time, success and reason, and the correction's probability (to 1e-9). The outcome's
free-text detail (how far from its spot the object came to rest, in mm) is compared too but
reported apart: under the real-time clock it varies by a millimetre from run to run. Prints each
difference and a summary; exits 0 when every episode decided alike, 1 otherwise, 2 on bad input.
"""
import json
import sys

FIELDS = ["reminder", "correction", "attention_peak_cell", "alert_sim_time_s", "success", "reason"]


def episodes(path):
    try:
        with open(path) as f:
            return {e["episode_id"]: e for e in json.load(f)["episodes"]}
    except (OSError, ValueError, KeyError) as e:
        print(f"same_decisions: {path}: {e}", file=sys.stderr)
        sys.exit(2)


def main():
    if len(sys.argv) != 3 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        sys.exit(0 if len(sys.argv) == 2 else 2)
    a, b = episodes(sys.argv[1]), episodes(sys.argv[2])
    differ = details = 0
    for eid in sorted(set(a) | set(b)):
        if eid not in a or eid not in b:
            print(f"{eid}: only in {'A' if eid in a else 'B'}")
            differ += 1
            continue
        diffs = [f for f in FIELDS if a[eid].get(f) != b[eid].get(f)]
        pa, pb = a[eid].get("correction_probability"), b[eid].get("correction_probability")
        if (pa is None) != (pb is None) or (pa is not None and abs(pa - pb) > 1e-9):
            diffs.append("correction_probability")
        if diffs:
            differ += 1
            print(f"{eid}: " + "; ".join(f"{f}: {a[eid].get(f)!r} | {b[eid].get(f)!r}"
                                        for f in diffs))
        elif a[eid].get("detail") != b[eid].get("detail"):
            details += 1
            print(f"{eid}: detail only: {a[eid].get('detail')!r} | {b[eid].get('detail')!r}")
    print(f"{len(set(a) | set(b))} episodes, {differ} decide differently, "
          f"{details} more differ in the outcome's detail only")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
