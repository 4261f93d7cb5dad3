#!/usr/bin/env bash
# Study throughput in lockstep (the study's clock) against the number of simulators and
# renderers: `h2r study --simulators S --concurrency K` for each S and K on this machine, and,
# with --netns, the same study across three network namespaces (deploy/netns-demo.sh with
# deploy/manifests/three-hosts.yaml, one of each, and three-hosts-two-simulators.yaml, two of
# each; needs root). Prints one line per run with the episodes per minute the report states
# (report.json study.episodes_per_minute: episodes over the wall time from the first request to
# the last outcome) and writes each study under OUT/.
#
#   deploy/throughput.sh [--bin DIR] [--out DIR] [--participants N] [--grid paper|full]
#                        [--seed S] [--concurrency "8"] [--simulators "1 2 3"] [--netns]
#                        [--domain D]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
bin="$root/build/bin"
out="$(mktemp -d /tmp/h2r-throughput-XXXXXX)"
participants=8
grid=full
seed=1
levels="8"
sims="1 2 3"
netns=0
domain=$(( 1 + ($$ % 200) ))
while [[ $# -gt 0 ]]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --participants) participants="$2"; shift 2 ;;
    --grid) grid="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --concurrency) levels="$2"; shift 2 ;;
    --simulators) sims="$2"; shift 2 ;;
    --netns) netns=1; shift ;;
    --domain) domain="$2"; shift 2 ;;
    -h|--help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "throughput: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
[[ -x "$bin/h2r" ]] || { echo "throughput: no $bin/h2r (build first, or --bin DIR)" >&2; exit 2; }
mkdir -p "$out"
out="$(cd "$out" && pwd)"

summary() {  # report.json -> "episodes successes wall_s per_minute"
  python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); s=r["study"]; m=r["metrics"]
print(m["episodes"], m["successes"], "%.1f" % s["episodes_wall_time_s"], "%.1f" % s["episodes_per_minute"])' "$1"
}

printf "%-12s %-11s %-12s %-9s %-10s %-9s %s\n" placement simulators concurrency episodes successes \
  wall_s episodes_per_min
for s in $sims; do
  for k in $levels; do
    dir="$out/sim$s-k$k"
    "$bin/h2r" study --participants "$participants" --grid "$grid" --seed "$seed" --simulators "$s" \
      --concurrency "$k" --domain "$domain" --out "$dir" 2> "$dir.log" ||
      { echo "throughput: study failed, $dir.log" >&2; exit 1; }
    read -r n ok wall epm < <(summary "$dir/report.json")
    printf "%-12s %-11s %-12s %-9s %-10s %-9s %s\n" one-host "$s" "$k" "$n" "$ok" "$wall" "$epm"
  done
done
if [[ $netns -eq 1 ]]; then
  for m in three-hosts three-hosts-two-simulators; do
    dir="$out/netns-$m"
    "$here/netns-demo.sh" --bin "$bin" --participants "$participants" --grid "$grid" --seed "$seed" \
      --domain "$domain" --manifest "$here/manifests/$m.yaml" --out "$dir" > "$dir.log" 2>&1 ||
      { echo "throughput: netns-demo failed, $dir.log" >&2; exit 1; }
    read -r n ok wall epm < <(summary "$dir/three-hosts/report.json")
    printf "%-12s %-11s %-12s %-9s %-10s %-9s %s\n" three-hosts "$([[ $m == three-hosts ]] && echo 1 || echo 2)" \
      8 "$n" "$ok" "$wall" "$epm"
  done
fi
echo "studies in $out"
