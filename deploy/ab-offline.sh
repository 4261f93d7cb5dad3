#!/usr/bin/env bash
# Offline A/B of the correction path: replays a study's recordings without what the
# encoder, fusion and corrector said (and without outcomes and heartbeats), runs a candidate
# encoder + fusion + corrector (a launch manifest) and a recorder against the replay, then
# prints `h2r score --compare` of the study (A) and the candidate (B) episode by episode.
#
#   deploy/ab-offline.sh --recordings STUDY/recordings --out DIR
#                        [--manifest deploy/manifests/candidate-encoder.yaml] [--domain D]
#                        [--rate R] [--bin DIR]
# Writes DIR/recordings/ (the candidate's episodes), DIR/compare.md, DIR/compare.json and
# DIR/logs/. What B holds: the candidate's ReminderEncoding, AttentionMap and CorrectionCommand
# for the same reminders and camera frames as A; no outcome (the arm does not move in a
# replay), so the table compares decisions: attention peak, whether it fell on the person's
# focus, the correction and whether it is the expected one.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
bin="$root/build/bin"
manifest="$here/manifests/candidate-encoder.yaml"
recordings=""
out=""
domain=$(( 1 + ($$ % 200) ))
rate=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --recordings) recordings="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --manifest) manifest="$2"; shift 2 ;;
    --domain) domain="$2"; shift 2 ;;
    --rate) rate="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "ab-offline: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
[[ -n "$recordings" && -d "$recordings" ]] || { echo "ab-offline: --recordings DIR is required" >&2; exit 2; }
[[ -n "$out" ]] || { echo "ab-offline: --out DIR is required" >&2; exit 2; }
[[ -x "$bin/h2r" ]] || { echo "ab-offline: no $bin/h2r (build first, or --bin DIR)" >&2; exit 2; }
shopt -s nullglob
files=("$recordings"/*.mcap)
[[ ${#files[@]} -gt 0 ]] || { echo "ab-offline: no .mcap files in $recordings" >&2; exit 2; }
mkdir -p "$out/recordings" "$out/logs"

launch_pid=""
cleanup() {
  local rc=$?
  if [[ -n "$launch_pid" ]]; then
    kill -TERM "$launch_pid" 2>/dev/null || true
    wait "$launch_pid" 2>/dev/null || true
  fi
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

"$bin/h2r" launch --manifest "$manifest" --host local --domain "$domain" --logs "$out/logs" \
  --out "$out/recordings" 2> "$out/logs/launch.log" &
launch_pid=$!
# Ready when every service of the manifest has started and the bus had time to match
# (an encoder that fits a model first says so in its log when done).
for _ in $(seq 600); do
  kill -0 "$launch_pid" 2>/dev/null || { echo "ab-offline: the candidate stopped; $out/logs/" >&2; exit 1; }
  if grep -q "h2r-recorder" "$out/logs/launch.log" 2>/dev/null &&
     { ! grep -q -- "--encoder, bow\|encoder: bow" "$manifest" ||
       grep -q "bag of words .* fitted" "$out/logs/h2r-language-encoder.log" 2>/dev/null; }; then
    break
  fi
  sleep 0.1
done
sleep 3
echo "ab-offline: replaying ${#files[@]} episodes from $recordings (rate $rate, domain $domain)"
"$bin/h2r" replay --domain "$domain" --rate "$rate" \
  --exclude 'h2r/(ReminderEncoding|AttentionMap|CorrectionCommand|EpisodeOutcome|EpisodeStatus|ServiceHeartbeat)$' \
  "${files[@]}" 2> "$out/logs/replay.log"
sleep 2
kill -TERM "$launch_pid"
wait "$launch_pid" || true
launch_pid=""
"$bin/h2r" score --compare "$recordings" "$out/recordings" > "$out/compare.md"
"$bin/h2r" score --compare "$recordings" "$out/recordings" --json > "$out/compare.json"
cat "$out/compare.md"
