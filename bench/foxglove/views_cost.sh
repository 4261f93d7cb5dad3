#!/usr/bin/env bash
# The cost of the Foxglove views the recorder writes (foxglove/views.h: a JPEG per camera frame,
# the scene at 10 Hz, two images per attention map): the same study with the recorder's
# foxglove_views on and off, in alternating runs side by side, each on a DDS domain of its own.
# Prints per run the study's episodes per minute, the recorder's CPU seconds and the size of the
# recordings, and the ratios of the medians. Not a test: it asserts nothing.
#
# usage: bench/foxglove/views_cost.sh [PAIRS (default 3)]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="$root/build/bin"
pairs="${1:-3}"
work="$(mktemp -d /tmp/h2r-views-bench.XXXXXX)"
launch_pid=""
cleanup() { [ -z "$launch_pid" ] || kill "$launch_pid" 2>/dev/null || true; }
trap cleanup EXIT

run() {  # run on|off INDEX
  local mode=$1 i=$2 domain=$((180 + RANDOM % 20)) out="$work/$1-$2"
  mkdir -p "$out/logs"  # launch writes the recorder's config there
  local manifest="$out/manifest.yaml"
  if [ "$mode" = on ]; then
    cp "$root/deploy/manifests/one-host.yaml" "$manifest"
  else
    sed 's/- {service: recorder, host: local}/- {service: recorder, host: local, config: {foxglove_views: false}}/' \
      "$root/deploy/manifests/one-host.yaml" > "$manifest"
  fi
  "$bin/h2r" launch --manifest "$manifest" --host local --domain "$domain" --out "$out/rec" \
    --logs "$out/logs" > "$out/launch.log" 2>&1 &
  launch_pid=$!
  sleep 4
  "$bin/h2r" study --no-launch --participants 1 --grid full --domain "$domain" \
    --out "$out/study" > "$out/study.log" 2>&1
  sleep 4  # the recorder closes each file 3 s after its outcome
  local rec
  rec=$(pgrep -f "h2r-recorder --domain $domain( |$)" | head -1)
  local ticks
  ticks=$(awk '{print $14 + $15}' "/proc/$rec/stat")
  kill "$launch_pid"; wait "$launch_pid" || true; launch_pid=""
  python3 - "$out" "$mode" "$ticks" "$(getconf CLK_TCK)" <<'PY'
import json, sys, os, glob
out, mode, ticks, hz = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
r = json.load(open(os.path.join(out, "study", "report.json")))
size = sum(os.path.getsize(f) for f in glob.glob(os.path.join(out, "rec", "*.mcap")))
print("%s %.2f %.2f %.1f" % (mode, r["study"]["episodes_per_minute"], ticks / hz, size / 1e6))
PY
}

results=()
for i in $(seq "$pairs"); do
  for mode in off on; do
    line=$(run "$mode" "$i")
    echo "run $i views $line  (episodes/min, recorder CPU s, recordings MB)"
    results+=("$line")
  done
done
printf '%s\n' "${results[@]}" | python3 -c '
import sys, statistics
rows = [l.split() for l in sys.stdin if l.strip()]
col = lambda mode, k: statistics.median(float(r[k]) for r in rows if r[0] == mode)
print("medians over %d pairs: episodes/min off %.2f on %.2f (ratio %.3f); recorder CPU s off %.2f "
      "on %.2f (ratio %.2f); recordings MB off %.1f on %.1f" % (
      len(rows) // 2, col("off", 1), col("on", 1), col("on", 1) / col("off", 1),
      col("off", 2), col("on", 2), col("on", 2) / col("off", 2), col("off", 3), col("on", 3)))
'
rm -rf "$work"
