#!/usr/bin/env bash
# The README's main command: install, build, and run `h2r study` with its defaults.
# Extra arguments go to `h2r study` (e.g. --participants 5 --out /tmp/study).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/deploy/build.sh"
exec "$root/build/bin/h2r" study "$@"
