#!/usr/bin/env bash
# Remakes the default model (model/default/h2r-at.ckpt) from nothing but this repository: the
# generator's datasets, the training, and the held-out evaluation. About an hour on 2 cores.
# Training sums its shards' gradients in a fixed order: the thread count does not change the
# weights.
#
#   model/make-default.sh [--bin DIR] [--work DIR] [--out FILE]
#
# --bin   the programs (default: build/bin)
# --work  where the datasets go, about 3.5 GB (default: a new folder under /tmp, removed after)
# --out   the checkpoint (default: ./h2r-at.ckpt; give model/default/h2r-at.ckpt to replace it)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="$root/build/bin" work="" out=""
usage() { sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "make-default: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
[[ -x "$bin/h2r" ]] || { echo "make-default: no $bin/h2r (build first: deploy/build.sh)" >&2; exit 2; }
keep_work=1
if [[ -z "$work" ]]; then work="$(mktemp -d /tmp/h2r-make-default-XXXXXX)"; keep_work=0; fi
mkdir -p "$work"
[[ -n "$out" ]] || out="$PWD/h2r-at.ckpt"
step() {
  local start=$SECONDS
  echo "make-default: $*" >&2
  "$@"
  echo "make-default: $(( SECONDS - start )) s" >&2
}
h2r="$bin/h2r"
common=(--samples 12000 --split train --reminders-per-frame 3)
step "$h2r" dataset "${common[@]}" --seed 12 --out "$work/ds12"
step "$h2r" dataset "${common[@]}" --seed 13 --out "$work/ds13"
step "$h2r" dataset "${common[@]}" --seed 14 --mistake wrong_region --samples-per-episode 2 \
  --out "$work/ds14"
step "$h2r" dataset "${common[@]}" --seed 16 --mistake wrong_action --scenario kitchen \
  --samples-per-episode 2 --out "$work/ds16"
step "$h2r" dataset "${common[@]}" --seed 17 --scenario factory --mistake wrong_region \
  --mistake wrong_pose --mistake wrong_action --samples-per-episode 2 --out "$work/ds17"
step "$h2r" train --data "$work/ds12" --data "$work/ds13" --data "$work/ds14" \
  --data "$work/ds16" --data "$work/ds17" --epochs 16 --attention-dim 128 --seed 1 --out "$out"
step "$h2r" dataset --samples 1200 --seed 9001 --split test --out "$work/test"
step "$h2r" eval --model "$out" --data "$work/test" --split test --json
if [[ $keep_work == 0 ]]; then rm -rf "$work"; fi
echo "make-default: $out" >&2
