#!/usr/bin/env python3
"""Compares the camera frames, segmentation images and camera views of two studies' recordings.

    bench/study/same_frames.py [--bin DIR] A B      (A, B: study folders with report.json and
                                                     recordings/)

Hashes every h2r/CameraImage, h2r/SegmentationImage and foxglove/camera/robot message
(h2r-bench-frames-digest) and compares those of the same episode and sim time, apart before and
after the episode's alert: before it both runs must agree byte for byte; after it, under the
real-time clock, the arm pauses at a wall-clock moment and the worlds drift apart by a millimetre
even between two runs of one build. Exits 0 when nothing before an alert differs, 1 otherwise.
"""
import json
import os
import subprocess
import sys


def main():
    args = sys.argv[1:]
    if not args or args[0] in ("-h", "--help"):
        print(__doc__.strip())
        sys.exit(0 if args else 2)
    bin_dir = os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../build/bin")
    if args[0] == "--bin":
        bin_dir, args = args[1], args[2:]
    if len(args) != 2:
        print("same_frames: give two study folders (--help)", file=sys.stderr)
        sys.exit(2)

    def load(study):
        rec = os.path.join(study, "recordings")
        files = sorted(os.path.join(rec, f) for f in os.listdir(rec) if f.endswith(".mcap"))
        out = subprocess.run([os.path.join(bin_dir, "h2r-bench-frames-digest")] + files,
                             check=True, capture_output=True, text=True).stdout
        digests = {}
        for line in out.splitlines():
            ep, topic, t, h = line.split()
            digests[(ep[:-len(".mcap")], topic, int(t))] = h
        with open(os.path.join(study, "report.json")) as f:
            alerts = {e["episode_id"]: e.get("alert_sim_time_s") for e in json.load(f)["episodes"]}
        return digests, alerts

    (a, alerts), (b, _) = load(args[0]), load(args[1])
    counts = {"before": [0, 0], "after": [0, 0]}
    for key in a.keys() & b.keys():
        alert = alerts.get(key[0])
        when = "before" if alert is None or key[2] < alert * 1e9 else "after"
        counts[when][0] += 1
        counts[when][1] += a[key] != b[key]
    print(f"only in A {len(a.keys() - b.keys())}, only in B {len(b.keys() - a.keys())}")
    for when, (n, d) in counts.items():
        print(f"{when} the alert: {n} messages in both, {d} differ")
    sys.exit(1 if counts["before"][1] else 0)


if __name__ == "__main__":
    main()
