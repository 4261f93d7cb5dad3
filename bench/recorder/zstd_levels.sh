#!/usr/bin/env bash
# What the recorder's zstd level costs on a study's own recordings: takes the zstd chunks of
# MCAP FILES..., decompresses them, and runs `zstd -b` (one thread, blocks of the files' mean
# chunk size) at each level; prints the ratio and MB/s per level, and the CPU-s per episode
# each would take (the uncompressed bytes per file / MB/s). Needs the zstd program.
#
#   bench/recorder/zstd_levels.sh [--levels "1 -1 -3"] [--max-mb 300] FILES.mcap...
set -euo pipefail
levels="1 -1 -3" max_mb=300
while [[ $# -gt 0 ]]; do
  case "$1" in
    --levels) levels="$2"; shift 2 ;;
    --max-mb) max_mb="$2"; shift 2 ;;
    -h|--help) sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    --) shift; break ;;
    -*) echo "zstd_levels: unknown option '$1' (--help)" >&2; exit 2 ;;
    *) break ;;
  esac
done
[[ $# -gt 0 ]] || { echo "zstd_levels: name the MCAP files (--help)" >&2; exit 2; }
command -v zstd > /dev/null || { echo "zstd_levels: needs the zstd program (apt-get install zstd)" >&2; exit 2; }
tmp="$(mktemp -d /tmp/h2r-zstd-XXXXXX)"
trap 'rm -rf "$tmp"' EXIT
# The chunk records' compressed bytes (MCAP opcode 0x06), one zstd frame each.
info="$(python3 - "$tmp/chunks.zst" "$@" <<'PY'
import struct, sys
out = open(sys.argv[1], 'wb'); n = unc = 0
for path in sys.argv[2:]:
    b = open(path, 'rb').read()
    if b[:8] != b'\x89MCAP0\r\n':
        print(f'zstd_levels: {path} is not an MCAP file', file=sys.stderr); sys.exit(2)
    i = 8
    while i + 9 <= len(b):
        op = b[i]; ln = struct.unpack_from('<Q', b, i + 1)[0]; c = i + 9
        if op == 0x06:
            usize = struct.unpack_from('<Q', b, c + 16)[0]; c += 28
            sl = struct.unpack_from('<I', b, c)[0]; name = b[c + 4:c + 4 + sl]; c += 4 + sl
            rl = struct.unpack_from('<Q', b, c)[0]; c += 8
            if name == b'zstd':
                out.write(b[c:c + rl]); n += 1; unc += usize
        i += 9 + ln
print(n, unc, len(sys.argv) - 2)
PY
)" || exit 2
read -r chunks unc files <<< "$info"
[[ "$chunks" -gt 0 ]] || { echo "zstd_levels: no zstd chunks in those files" >&2; exit 1; }
zstd -d -q -f "$tmp/chunks.zst" -o "$tmp/all.raw"
head -c $((max_mb * 1000000)) "$tmp/all.raw" > "$tmp/raw"
block=$((unc / chunks))
echo "$files files, $chunks zstd chunks, $unc bytes uncompressed ($((unc / files)) per file), mean chunk $block B; benchmarking $(stat -c %s "$tmp/raw") B"
printf '%-6s %8s %10s %18s\n' level ratio "MB/s" "CPU-s per file"
for lv in $levels; do
  if [[ "$lv" == -* ]]; then flag="--fast=${lv#-}"; else flag="-$lv"; fi
  line="$(zstd -b $flag -i2 -B"$block" "$tmp/raw" 2>&1 | tr '\r' '\n' | grep -E '\(x[0-9.]+\)' | tail -1)"
  ratio="$(sed -E 's/.*\(x([0-9.]+)\).*/\1/' <<< "$line")"
  speed="$(sed -E 's/.*\(x[0-9.]+\), *([0-9.]+) MB\/s.*/\1/' <<< "$line")"
  printf '%-6s %8s %10s %18.3f\n' "$lv" "$ratio" "$speed" "$(echo "$unc / $files / ($speed * 1000000)" | bc -l)"
done
