#!/usr/bin/env bash
# CPU per episode of two builds compared under the same load: runs cpu_profile.sh for build A
# and build B at the same time (on two DDS domains), N times, and prints per program the mean
# (range) CPU-s per episode of each, B / A of the means and B / A of each pair. Run one after the
# other, two runs of one build differ by ~10 % on a machine others load; side by side, by ~1 %.
#
#   bench/study/cpu_pairs.sh --a DIR --b DIR [--pairs N] [--domains DA,DB] [--out DIR] \
#       -- STUDY_ARGS...        (e.g. -- --participants 4 --grid paper --seed 1)
# Defaults: 3 pairs, domains 224,225, the profiles under a temporary folder (printed).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
a="" b="" pairs=3 domains="224,225" out=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --a) a="$2"; shift 2 ;;
    --b) b="$2"; shift 2 ;;
    --pairs) pairs="$2"; shift 2 ;;
    --domains) domains="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --) shift; break ;;
    -h|--help) sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "cpu_pairs: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
[[ -x "$a/h2r" && -x "$b/h2r" ]] || { echo "cpu_pairs: --a and --b must be folders with h2r (build/bin copies)" >&2; exit 2; }
[[ "$pairs" =~ ^[1-9][0-9]*$ ]] || { echo "cpu_pairs: --pairs must be a positive number" >&2; exit 2; }
[[ "$domains" =~ ^[0-9]+,[0-9]+$ ]] || { echo "cpu_pairs: --domains is DA,DB" >&2; exit 2; }
da="${domains%,*}" db="${domains#*,}"
[[ -n "$out" ]] || out="$(mktemp -d /tmp/h2r-cpu-pairs-XXXXXX)"
mkdir -p "$out"
for ((i = 1; i <= pairs; ++i)); do
  "$here/cpu_profile.sh" --bin "$a" -- "$@" --domain "$da" > "$out/a$i.txt" 2>&1 & pa=$!
  "$here/cpu_profile.sh" --bin "$b" -- "$@" --domain "$db" > "$out/b$i.txt" 2>&1 & pb=$!
  ok=1
  wait "$pa" || ok=0
  wait "$pb" || ok=0
  [[ $ok == 1 ]] || { echo "cpu_pairs: pair $i failed, see $out/a$i.txt and $out/b$i.txt" >&2; exit 1; }
  echo "pair $i done $(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg)"
done
python3 - "$out" "$pairs" <<'PY'
import re, statistics as st, sys
out, n = sys.argv[1], int(sys.argv[2])
def load(path):
    d = {}
    for line in open(path):
        m = re.match(r'^(h2r\S*|all)\s+[\d.]+\s+[\d.]+%\s+([\d.]+)$', line.strip())
        if m: d[m.group(1)] = float(m.group(2))
        m = re.match(r'^study: \d+ episodes, [\d.]+ s wall, ([\d.]+) episodes/min', line)
        if m: d['_epm'] = float(m.group(1))
    return d
A = [load(f'{out}/a{i}.txt') for i in range(1, n + 1)]
B = [load(f'{out}/b{i}.txt') for i in range(1, n + 1)]
progs = sorted((p for p in A[0] if not p.startswith('_') and p != 'all'), key=lambda p: -A[0][p])
print('| program (comm) | A: mean (range) | B: mean (range) | B / A | per pair |')
print('|---|---|---|---|---|')
for p in progs + ['all']:
    a = [x.get(p, 0.0) for x in A]; b = [x.get(p, 0.0) for x in B]
    per = ', '.join(f'{y / x:.2f}' if x else '-' for x, y in zip(a, b))
    ratio = st.mean(b) / st.mean(a) if st.mean(a) else float('nan')
    print(f'| {p} | {st.mean(a):.3f} ({min(a):.2f}-{max(a):.2f}) | {st.mean(b):.3f} '
          f'({min(b):.2f}-{max(b):.2f}) | {ratio:.2f} | {per} |')
print('episodes/min, A:', ', '.join(str(x.get('_epm')) for x in A), '; B:',
      ', '.join(str(x.get('_epm')) for x in B))
PY
echo "profiles: $out"
