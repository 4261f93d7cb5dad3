#!/usr/bin/env bash
# Installs what is missing and builds everything into build/ (binaries in build/bin/).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/deploy/install.sh"
extra=()
[ "${CI:-}" = "true" ] && extra+=(-DH2R_WERROR=ON)
cmake -S "$root" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "${extra[@]}"
cmake --build "$root/build" -j "${H2R_JOBS:-2}"
