#!/usr/bin/env bash
# The README's test command: install, build, and run the whole test suite.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/deploy/build.sh"
# The reference MCAP readers (npm, test tooling only).
if [ -f "$root/tests/recorder/js/package.json" ]; then
  (cd "$root/tests/recorder/js" && npm ci --no-audit --no-fund --loglevel=error)
fi
# The console's browser test drives Debian's Chromium with puppeteer-core (never a download).
if [ -f "$root/tests/services/console/js/package.json" ]; then
  (cd "$root/tests/services/console/js" &&
     PUPPETEER_SKIP_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error)
fi
# Foxglove's WebSocket client, for the bridge test (npm, test tooling only).
if [ -f "$root/tests/foxglove/js/package.json" ]; then
  (cd "$root/tests/foxglove/js" && npm ci --no-audit --no-fund --loglevel=error)
fi
cd "$root/build"
ctest --output-on-failure -j "${H2R_TEST_JOBS:-2}" --timeout 900
