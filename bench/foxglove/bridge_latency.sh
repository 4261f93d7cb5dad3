#!/usr/bin/env bash
# The cost of watching: `h2r study`'s alert latency (Reminder -> CorrectionCommand, p50 over the
# study's episodes) with `h2r bridge` serving a Foxglove client subscribed to every topic (the
# Foxglove views included), against the same study without it (in real time, the clock of
# latency studies), in alternating runs side by side
# (off, on, off, on, ...), each on a DDS domain of its own. Prints every run and the ratio of the
# medians of the runs' p50s. Not a test: it asserts nothing.
#
# usage: bench/foxglove/bridge_latency.sh [PAIRS (default 3)] [extra h2r study arguments...]
#   needs: build/bin/h2r (built), tests/foxglove/js/node_modules (npm ci there)
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="$root/build/bin"
pairs="${1:-3}"
shift || true
work="$(mktemp -d /tmp/h2r-bridge-bench.XXXXXX)"
client_js="$root/tests/foxglove/js/bridge_client.mjs"
[ -d "$root/tests/foxglove/js/node_modules/@foxglove/ws-protocol" ] ||
  { echo "run npm ci in tests/foxglove/js" >&2; exit 2; }
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

run() {  # run MODE INDEX -> prints "MODE p50 episodes_per_minute"
  local mode=$1 i=$2 domain=$((180 + RANDOM % 20)) out="$work/$1-$2"
  shift 2  # the rest: extra h2r study arguments
  mkdir -p "$out"
  local bridge_pid="" client_pid=""
  if [ "$mode" = on ]; then
    "$bin/h2r" bridge --domain "$domain" --port 0 2> "$out/bridge.log" &
    bridge_pid=$!; pids+=("$bridge_pid")
    for _ in $(seq 100); do grep -q "serving domain" "$out/bridge.log" && break; sleep 0.1; done
    local url
    url=$(grep -o "ws://127.0.0.1:[0-9]*" "$out/bridge.log" | head -1)
    node "$client_js" "$url" --all --seconds 3600 > "$out/client.json" 2> "$out/client.log" &
    client_pid=$!; pids+=("$client_pid")
    sleep 1
  fi
  "$bin/h2r" study --real-time --participants 1 --grid full --domain "$domain" --out "$out/study" "$@" \
    > "$out/study.log" 2>&1
  if [ -n "$client_pid" ]; then kill "$client_pid" 2>/dev/null || true; wait "$client_pid" || true; fi
  if [ -n "$bridge_pid" ]; then kill "$bridge_pid"; wait "$bridge_pid" || true; fi
  python3 - "$out/study/report.json" "$mode" "$out/client.json" <<'PY'
import json, sys, os
r = json.load(open(sys.argv[1]))
m = r["metrics"]
received = ""
if sys.argv[2] == "on" and os.path.exists(sys.argv[3]) and os.path.getsize(sys.argv[3]) > 0:
    c = json.load(open(sys.argv[3]))
    received = " client got %d messages on %d topics" % (
        sum(v["messages"] for v in c["received"].values()),
        sum(1 for v in c["received"].values() if v["messages"] > 0))
print("%s %.2f ms p50, %.1f episodes/min%s" % (sys.argv[2], m["latency_ms"]["p50"],
                                              r["study"]["episodes_per_minute"], received))
PY
}

results=()
for i in $(seq "$pairs"); do
  for mode in off on; do
    line=$(run "$mode" "$i" "$@")
    echo "run $i $line"
    results+=("$line")
  done
done
printf '%s\n' "${results[@]}" | python3 -c '
import sys, statistics
rows = [l.split() for l in sys.stdin if l.strip()]
off = [float(r[1]) for r in rows if r[0] == "off"]
on = [float(r[1]) for r in rows if r[0] == "on"]
mo, mn = statistics.median(off), statistics.median(on)
print("alert latency p50 (ms), median over %d runs each: without a bridge client %.2f, with %.2f; "
      "ratio with/without %.3f" % (len(off), mo, mn, mn / mo))
'
rm -rf "$work"
