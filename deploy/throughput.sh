#!/usr/bin/env bash
# Study throughput in lockstep (the study's clock) at --concurrency 1, 2, 4, with one simulator
# (the study launches the eight services) and with two (deploy/manifests/two-simulators.yaml
# under `h2r launch --lockstep`, the study with --no-launch). Prints one line per run with the
# episodes per minute the report states (report.json study.episodes_per_minute: episodes over
# the wall time from the first request to the last outcome) and writes each study under OUT/.
#
#   deploy/throughput.sh [--bin DIR] [--out DIR] [--participants N] [--grid paper|full]
#                        [--concurrency "1 2 4"] [--simulators "1 2"] [--domain D]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
bin="$root/build/bin"
out="$(mktemp -d /tmp/h2r-throughput-XXXXXX)"
participants=2
grid=full
levels="1 2 4"
sims="1 2"
domain=$(( 1 + ($$ % 200) ))
while [[ $# -gt 0 ]]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --participants) participants="$2"; shift 2 ;;
    --grid) grid="$2"; shift 2 ;;
    --concurrency) levels="$2"; shift 2 ;;
    --simulators) sims="$2"; shift 2 ;;
    --domain) domain="$2"; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "throughput: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
[[ -x "$bin/h2r" ]] || { echo "throughput: no $bin/h2r (build first, or --bin DIR)" >&2; exit 2; }
mkdir -p "$out"
launch_pid=""
trap '[[ -n "$launch_pid" ]] && kill -TERM "$launch_pid" 2>/dev/null && wait "$launch_pid" 2>/dev/null; true' EXIT

summary() {  # report.json -> "episodes successes wall_s per_minute"
  python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); s=r["study"]; m=r["metrics"]
print(m["episodes"], m["successes"], "%.1f" % s["episodes_wall_time_s"], "%.1f" % s["episodes_per_minute"])' "$1"
}

printf "%-11s %-11s %-9s %-10s %-9s %s\n" simulators concurrency episodes successes wall_s episodes_per_min
for s in $sims; do
  for k in $levels; do
    dir="$out/sim$s-k$k"
    if [[ "$s" == 1 ]]; then
      "$bin/h2r" study --participants "$participants" --grid "$grid" --concurrency "$k" \
        --domain "$domain" --out "$dir" 2> "$dir.log" || { echo "throughput: study failed, $dir.log" >&2; exit 1; }
    else
      [[ "$s" == 2 ]] || { echo "throughput: --simulators takes 1 and 2 (two-simulators.yaml)" >&2; exit 2; }
      mkdir -p "$dir/logs"
      "$bin/h2r" launch --manifest "$here/manifests/two-simulators.yaml" --host local --lockstep \
        --domain "$domain" --logs "$dir/logs" --out "$dir/recordings" 2> "$dir/logs/launch.log" &
      launch_pid=$!
      "$bin/h2r" study --no-launch --participants "$participants" --grid "$grid" --concurrency "$k" \
        --domain "$domain" --out "$dir" 2> "$dir.log" || { echo "throughput: study failed, $dir.log" >&2; exit 1; }
      kill -TERM "$launch_pid"; wait "$launch_pid" || true; launch_pid=""
    fi
    read -r n ok wall epm < <(summary "$dir/report.json")
    printf "%-11s %-11s %-9s %-10s %-9s %s\n" "$s" "$k" "$n" "$ok" "$wall" "$epm"
  done
done
echo "studies in $out"
