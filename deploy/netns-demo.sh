#!/usr/bin/env bash
# Three hosts on one machine: three network namespaces, each with its own address on a
# bridge (in a fourth namespace, the "switch"), multicast off on every link, and the services
# of deploy/manifests/three-hosts.yaml started per host with `h2r launch --manifest --host`:
#   10.99.0.1 sim    simulator, renderer
#   10.99.0.2 model  language encoder, attention fusion, corrector
#   10.99.0.3 study  instructor, trust tracker, recorder, and `h2r study --no-launch`
# DDS discovers the peers by unicast (deploy/cyclonedds/multi-host.xml). The study runs in
# lockstep (its default clock: the services get --lockstep). Then, with --compare, the same
# study on one host (loopback) and an episode-by-episode comparison: the outcomes must be the
# same, and `h2r diff` must find the two studies the same apart from the wall clock. With --secure, every participant on both (services, study) runs
# under its DDS Security identity of a PKI made for the run (deploy/security/make-pki.sh;
# docs/security.md). Needs root (ip netns). Everything it made is removed on exit, whatever
# happens.
#
#   sudo deploy/netns-demo.sh [--bin DIR] [--out DIR] [--participants N] [--grid paper|full]
#                             [--seed S] [--domain D] [--compare] [--manifest FILE]
#                             [--secure [--protection authenticated|encrypted]]
# --manifest places the services on the same three hosts otherwise (default
# deploy/manifests/three-hosts.yaml; three-hosts-two-simulators.yaml runs two of each).
# Exit status: 0 when the study completed (and, with --compare, every episode matched),
# 1 when it failed, 2 on bad usage, 77 when network namespaces cannot be made here.
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
bin="$root/build/bin"
out=""
participants=1
grid=paper
seed=7
compare=0
secure=0
protection=authenticated
domain=$(( 1 + ($$ % 200) ))
manifest="$root/deploy/manifests/three-hosts.yaml"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --participants) participants="$2"; shift 2 ;;
    --grid) grid="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --compare) compare=1; shift ;;
    --domain) domain="$2"; shift 2 ;;
    --secure) secure=1; shift ;;
    --protection) protection="$2"; shift 2 ;;
    --manifest) manifest="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"; shift 2 ;;
    -h|--help) sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "netns-demo: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
[[ -x "$bin/h2r" ]] || { echo "netns-demo: no $bin/h2r (build first, or --bin DIR)" >&2; exit 2; }
[[ -f "$manifest" ]] || { echo "netns-demo: no manifest $manifest" >&2; exit 2; }
tag="h2r$$"                       # names of this run's namespaces and links (<= 15 chars)
[[ -n "$out" ]] || out="$(mktemp -d /tmp/h2r-netns-XXXXXX)"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
security=()
if [[ $secure -eq 1 ]]; then
  "$root/deploy/security/make-pki.sh" "$out/pki" --force
  security=(--secure "$out/pki" --protection "$protection")
fi

hosts=(sim model study)
declare -A address=([sim]=10.99.0.1 [model]=10.99.0.2 [study]=10.99.0.3)
switch="$tag-sw"
launch_pids=()

cleanup() {
  local rc=$?
  set +e
  for pid in "${launch_pids[@]}"; do kill -TERM "$pid" 2>/dev/null; done
  for pid in "${launch_pids[@]}"; do
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
  done
  for h in "${hosts[@]}" sw; do
    ns="$tag-$h"
    ip netns list 2>/dev/null | grep -q "^$ns\b" || continue
    # Anything of ours still inside the namespace.
    for pid in $(ip netns pids "$ns" 2>/dev/null); do kill -KILL "$pid" 2>/dev/null; done
    ip netns del "$ns" 2>/dev/null
  done
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

if [[ $EUID -ne 0 ]] || ! ip netns add "$switch" 2>/dev/null; then
  echo "netns-demo: cannot create network namespaces here (needs root and ip netns)" >&2
  exit 77
fi

# The switch: a bridge; each host: a veth pair with one end on the bridge.
ip -n "$switch" link set lo up
ip -n "$switch" link add br0 type bridge
ip -n "$switch" link set br0 multicast off
ip -n "$switch" link set br0 up
i=0
for h in "${hosts[@]}"; do
  ns="$tag-$h"
  i=$((i + 1))
  ip netns add "$ns"
  ip -n "$ns" link set lo up
  ip link add "${tag}h$i" netns "$ns" type veth peer name "p${tag}h$i" netns "$switch"
  ip -n "$ns" link set "${tag}h$i" name eth0
  ip -n "$ns" addr add "${address[$h]}/24" dev eth0
  ip -n "$ns" link set eth0 multicast off
  ip -n "$ns" link set eth0 up
  ip -n "$switch" link set "p${tag}h$i" master br0
  ip -n "$switch" link set "p${tag}h$i" multicast off
  ip -n "$switch" link set "p${tag}h$i" up
done
for h in sim model; do
  command -v ping > /dev/null || break
  if ! ip netns exec "$tag-study" ping -c 1 -W 2 "${address[$h]}" > /dev/null; then
    echo "netns-demo: study cannot reach $h at ${address[$h]}" >&2
    exit 1
  fi
done
echo "netns-demo: hosts sim ${address[sim]}, model ${address[model]}, study ${address[study]}" \
     "(namespaces $tag-*), domain $domain, output $out"

# Each host's services, under its own host name (a UTS namespace of its own).
mkdir -p "$out/three-hosts/recordings"
for h in "${hosts[@]}"; do
  mkdir -p "$out/logs/$h"
  ip netns exec "$tag-$h" unshare --uts sh -c \
    "hostname h2r-$h; exec \"$bin/h2r\" launch --manifest \"$manifest\" --host $h --domain $domain \
       --lockstep --logs \"$out/logs/$h\" --out \"$out/three-hosts/recordings\" ${security[*]}" \
    > "$out/logs/$h/launch.log" 2>&1 &
  launch_pids+=($!)
done
"$bin/h2r" launch --manifest "$manifest" --host study --print-cyclonedds > "$out/logs/study/study-cyclonedds.xml"
echo "netns-demo: three-host study (participants $participants, grid $grid, seed $seed$(
  [[ $secure -eq 1 ]] && echo ", DDS Security $protection"))"
set +e
ip netns exec "$tag-study" unshare --uts sh -c \
  "hostname h2r-study; CYCLONEDDS_URI=file://$out/logs/study/study-cyclonedds.xml exec \"$bin/h2r\" \
     study --no-launch --participants $participants --grid $grid --seed $seed --domain $domain \
     --out \"$out/three-hosts\" ${security[*]}" 2> "$out/three-hosts.log"
rc=$?
set -e
tail -n 3 "$out/three-hosts.log" | tr '\r' '\n' | tail -n 3
if [[ $rc -ne 0 ]]; then
  echo "netns-demo: the three-host study failed ($rc); logs in $out/logs/ and $out/three-hosts.log" >&2
  exit 1
fi
# Which host served what (host names from the heartbeats).
if command -v python3 > /dev/null; then
  python3 - "$out/three-hosts/report.json" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
hosts = {}
for s in r["services"]:
    hosts.setdefault(s["host"], []).append(s["service"])
for h in sorted(hosts):
    print("  %-10s %s" % (h, " ".join(sorted(hosts[h]))))
EOF
fi

if [[ $compare -eq 1 ]]; then
  for pid in "${launch_pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  echo "netns-demo: the same study on one host (loopback, domain $((domain + 1)))"
  set +e
  "$bin/h2r" study --participants "$participants" --grid "$grid" --seed "$seed" \
    --domain $((domain + 1)) --out "$out/one-host" "${security[@]}" 2> "$out/one-host.log"
  rc=$?
  set -e
  if [[ $rc -ne 0 ]]; then
    echo "netns-demo: the one-host study failed ($rc); see $out/one-host.log" >&2
    exit 1
  fi
  "$bin/h2r" score --compare "$out/one-host/recordings" "$out/three-hosts/recordings" \
    > "$out/compare.md"
  "$bin/h2r" score --compare "$out/one-host/recordings" "$out/three-hosts/recordings" --json \
    > "$out/compare.json"
  tail -n 9 "$out/compare.md"
  if ! grep -q '"differing": 0' "$out/compare.json" || ! grep -q '"only_a": 0' "$out/compare.json" \
     || ! grep -q '"only_b": 0' "$out/compare.json"; then
    echo "netns-demo: the episodes differ between one host and three hosts ($out/compare.md)" >&2
    exit 1
  fi
  echo "netns-demo: every episode has the same outcome on one host and on three"
  # Lockstep (the study's clock): the same report episodes and recordings, apart from the wall
  # clock.
  if ! "$bin/h2r" diff "$out/one-host" "$out/three-hosts" > "$out/diff.txt"; then
    tail -n 14 "$out/diff.txt"
    echo "netns-demo: the studies differ apart from the wall clock ($out/diff.txt)" >&2
    exit 1
  fi
  tail -n 5 "$out/diff.txt"
fi
echo "netns-demo: done; reports in $out"
