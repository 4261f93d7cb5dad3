#!/usr/bin/env bash
# The same lockstep study, three ways: on an idle machine, with a CPU hog on every core, and (as
# root, with --netns) across three network namespaces (deploy/netns-demo.sh, which also runs the
# one-host study); then `h2r diff` of each against the idle one. Prints each run's episodes a
# minute and whether the studies are the same apart from the wall clock. Not a test: the ctest
# `study_test` checks a small version (16 episodes, idle against loaded).
#
#   bench/study/determinism.sh [--bin DIR] [--out DIR] [--participants N] [--seed S] [--netns]
#                              [--domain D]   (default: one of 21-40, the study tests' band)
# Exit status: 0 all the same, 1 a difference or a failed study, 2 bad usage.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="$root/build/bin"
out="$(mktemp -d /tmp/h2r-determinism-XXXXXX)"
participants=50
seed=1
netns=0
domain=$(( 21 + ($$ % 20) ))
while [[ $# -gt 0 ]]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --participants) participants="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --netns) netns=1; shift ;;
    --domain) domain="$2"; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "determinism: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
[[ -x "$bin/h2r" ]] || { echo "determinism: no $bin/h2r (build first, or --bin DIR)" >&2; exit 2; }
mkdir -p "$out"
hogs=()
trap 'for h in "${hogs[@]}"; do kill "$h" 2> /dev/null || true; done' EXIT

rate() {  # report.json -> "episodes successes per_minute clock"
  python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); s=r["study"]; m=r["metrics"]
print(m["episodes"], m["successes"], "%.1f" % s["episodes_per_minute"], s.get("clock"))' "$1"
}
study() {  # NAME: the study into $out/NAME
  "$bin/h2r" study --participants "$participants" --seed "$seed" --domain "$domain" \
    --out "$out/$1" 2> "$out/$1.log" || { echo "determinism: the $1 study failed ($out/$1.log)" >&2; exit 1; }
  echo "$1: $(rate "$out/$1/report.json") (episodes, successes, episodes/min, clock)"
}
same() {  # NAME: h2r diff of idle and NAME
  if "$bin/h2r" diff "$out/idle" "$out/$1" > "$out/diff-$1.txt"; then
    echo "idle vs $1: $(tail -n 1 "$out/diff-$1.txt") ($(grep -E 'compared' "$out/diff-$1.txt" | tr -s ' ' | paste -sd';'))"
  else
    echo "idle vs $1: THEY DIFFER, see $out/diff-$1.txt"; head -n 14 "$out/diff-$1.txt"; status=1
  fi
}
status=0
echo "determinism: $participants participants, seed $seed, $(nproc) cores, into $out"
study idle
for _ in $(seq "$(nproc)"); do sh -c 'while :; do :; done' & hogs+=($!); done
study loaded
for h in "${hogs[@]}"; do kill "$h" 2> /dev/null || true; done
hogs=()
same loaded
if [[ $netns -eq 1 ]]; then
  "$root/deploy/netns-demo.sh" --bin "$bin" --out "$out/netns" --participants "$participants" \
    --grid paper --seed "$seed" > "$out/netns.log" 2>&1 ||
    { echo "determinism: the three-namespace study failed ($out/netns.log)" >&2; exit 1; }
  echo "three namespaces: $(rate "$out/netns/three-hosts/report.json")"
  ln -sfn "$out/netns/three-hosts" "$out/netns-three-hosts"
  same netns-three-hosts
fi
exit $status
