#!/usr/bin/env bash
# The README's test command: install, build, and run the whole test suite.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/deploy/build.sh"
# The reference MCAP readers (npm, test tooling only).
if [ -f "$root/tests/recorder/js/package.json" ]; then
  (cd "$root/tests/recorder/js" && npm ci --no-audit --no-fund --loglevel=error)
fi
# Foxglove's WebSocket client, for the bridge test (npm, test tooling only).
if [ -f "$root/tests/foxglove/js/package.json" ]; then
  (cd "$root/tests/foxglove/js" && npm ci --no-audit --no-fund --loglevel=error)
fi
cd "$root/build"
ctest --output-on-failure -j "${H2R_TEST_JOBS:-2}" --timeout 900
