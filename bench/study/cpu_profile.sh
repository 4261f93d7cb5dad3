#!/usr/bin/env bash
# Where the CPU goes in a study: runs `h2r study ARGS...` and samples the CPU time (utime + stime
# from /proc/PID/stat) of the study and of the services it started (its children) twice a
# second; prints, per program, the CPU seconds and the share of the wall time, then the CPU
# seconds per episode (report.json). Other h2r processes on the machine (another study, a test)
# are not counted.
#
#   bench/study/cpu_profile.sh [--bin DIR] -- STUDY_ARGS...      (e.g. -- --participants 4)
# The study's --out is chosen here (a temporary folder, printed) unless STUDY_ARGS name one.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="$root/build/bin"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --) shift; break ;;
    -h|--help) sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "cpu_profile: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
[[ -x "$bin/h2r" ]] || { echo "cpu_profile: no $bin/h2r (build first, or --bin DIR)" >&2; exit 2; }
out=""
args=("$@")
for ((i = 0; i < ${#args[@]}; ++i)); do [[ "${args[$i]}" == --out ]] && out="${args[$((i + 1))]}"; done
if [[ -z "$out" ]]; then out="$(mktemp -d /tmp/h2r-cpu-XXXXXX)/study"; args+=(--out "$out"); fi
samples="$(mktemp /tmp/h2r-cpu-samples-XXXXXX)"
trap 'rm -f "$samples"' EXIT
start=$(date +%s.%N)
"$bin/h2r" study "${args[@]}" 2> "$out.log" &
study=$!
tick=$(getconf CLK_TCK)
while kill -0 "$study" 2> /dev/null; do
  for stat in /proc/[0-9]*/stat; do
    { read -r line < "$stat"; } 2> /dev/null || continue
    comm="${line#*(}"; comm="${comm%%)*}"
    [[ "$comm" == h2r* ]] || continue
    rest="${line##*) }"
    read -r -a f <<< "$rest"
    pid="${stat#/proc/}"; pid="${pid%/stat}"
    [[ "$pid" == "$study" || "${f[1]}" == "$study" ]] || continue  # f[1]: the parent's pid
    echo "$pid $comm $(( f[11] + f[12] ))" >> "$samples"   # utime + stime, clock ticks
  done
  sleep 0.5
done
wait "$study" || { echo "cpu_profile: the study failed (exit $?), see $out.log" >&2; exit 1; }
wall=$(echo "$(date +%s.%N) - $start" | bc)
python3 - "$samples" "$tick" "$wall" "$out/report.json" <<'PY'
import collections, json, sys
samples, tick, wall, report = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
last = {}
for line in open(samples):
    pid, comm, t = line.split()
    last[(pid, comm)] = int(t)
by = collections.Counter()
for (pid, comm), t in last.items():
    by[comm] += t / tick
r = json.load(open(report))
n = r["metrics"]["episodes"]
print(f"study: {n} episodes, {wall:.1f} s wall, {r['study'].get('episodes_per_minute', 0):.1f} episodes/min "
      f"(report), mode {r['study'].get('clock', 'real_time')}")
print(f"{'program':<24} {'cpu_s':>8} {'% of wall':>9} {'cpu_s/episode':>13}")
for comm, s in by.most_common():
    print(f"{comm:<24} {s:8.1f} {100 * s / wall:8.1f}% {s / max(n, 1):13.3f}")
tot = sum(by.values())
print(f"{'all':<24} {tot:8.1f} {100 * tot / wall:8.1f}% {tot / max(n, 1):13.3f}")
PY
echo "study folder: $out"
