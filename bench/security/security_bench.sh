#!/usr/bin/env bash
# The cost of DDS Security, side by side in one run: the same study (same seed, same
# episodes) without security, with every topic authenticated (signed), and with every topic
# encrypted, in interleaved rounds so that the machine's noise falls on all three alike.
# For each: the alert latency p50 (Reminder published -> CorrectionCommand at the simulator,
# the study's latency_ms) over every episode of its rounds, and episodes a minute (episodes
# over the wall time of their episodes, the study's episodes_per_minute), then each as a
# ratio to plain. Prints a table and one JSON line. Not a test: it asserts nothing.
#
#   bench/security/security_bench.sh [--rounds R] [--participants N] [--grid paper|full]
#                                    [--seed S] [--domain D] [--bin DIR] [--out DIR]
# Exit status: 0 done, 1 a study failed, 2 bad usage.
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="$root/build/bin"
rounds=2
participants=1
grid=paper
seed=7
domain=$(( 1 + ($$ % 200) ))
out=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --rounds) rounds="$2"; shift 2 ;;
    --participants) participants="$2"; shift 2 ;;
    --grid) grid="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --domain) domain="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "security_bench: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
[[ -x "$bin/h2r" ]] || { echo "security_bench: no $bin/h2r (build first, or --bin DIR)" >&2; exit 2; }
[[ -n "$out" ]] || out="$(mktemp -d /tmp/h2r-security-bench-XXXXXX)"
mkdir -p "$out"
out="$(cd "$out" && pwd)"

"$root/deploy/security/make-pki.sh" "$out/pki" --force > /dev/null
modes=(plain authenticated encrypted)
echo "security_bench: $rounds round(s) of ${modes[*]}, participants $participants, grid $grid," \
     "seed $seed, domain $domain, output $out ($(date -u +%Y-%m-%dT%H:%MZ), $(nproc) cores)"
for r in $(seq "$rounds"); do
  for m in "${modes[@]}"; do
    args=(study --real-time --participants "$participants" --grid "$grid" --seed "$seed" --domain "$domain"
          --out "$out/$m-$r")
    [[ "$m" == plain ]] || args+=(--secure "$out/pki" --protection "$m")
    if ! "$bin/h2r" "${args[@]}" 2> "$out/$m-$r.log"; then
      echo "security_bench: the $m study of round $r failed; see $out/$m-$r.log" >&2
      exit 1
    fi
    echo "  round $r $m done"
  done
done

python3 - "$out" "$rounds" <<'EOF'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
rows = {}
for m in ("plain", "authenticated", "encrypted"):
    lat, episodes, wall, ok = [], 0, 0.0, 0
    for r in range(1, rounds + 1):
        rep = json.load(open(f"{out}/{m}-{r}/report.json"))
        for e in rep["episodes"]:
            if e.get("latency_ms") is not None:
                lat.append(e["latency_ms"])
            ok += bool(e.get("success"))
        episodes += len(rep["episodes"])
        wall += rep["study"]["episodes_wall_time_s"]
    rows[m] = {"alerts": len(lat), "latency_p50_ms": statistics.median(lat) if lat else None,
               "episodes_per_minute": episodes / wall * 60 if wall else None,
               "episodes": episodes, "successes": ok}
base = rows["plain"]
print("\n%-14s %7s %12s %9s %14s %9s %10s" % ("mode", "alerts", "p50 ms", "x plain",
                                                "episodes/min", "x plain", "successes"))
for m, v in rows.items():
    v["latency_ratio"] = v["latency_p50_ms"] / base["latency_p50_ms"] if base["latency_p50_ms"] else None
    v["throughput_ratio"] = (v["episodes_per_minute"] / base["episodes_per_minute"]
                             if base["episodes_per_minute"] else None)
    print("%-14s %7d %12.2f %9.2f %14.2f %9.2f %7d/%d" % (
        m, v["alerts"], v["latency_p50_ms"], v["latency_ratio"], v["episodes_per_minute"],
        v["throughput_ratio"], v["successes"], v["episodes"]))
print(json.dumps({"bench": "security", "rounds": rounds, "modes": rows}))
EOF
