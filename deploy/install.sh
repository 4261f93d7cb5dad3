#!/usr/bin/env bash
# Installs the Debian packages the project builds, tests and runs with. Idempotent: packages
# already present are skipped, and nothing is downloaded when all are there.
set -euo pipefail

packages=(
  build-essential cmake pkg-config ninja-build
  cyclonedds-dev cyclonedds-tools
  libeigen3-dev libopencv-dev libode-dev libassimp-dev
  libegl-dev libgl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri libgbm1
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libyaml-cpp-dev
  libzstd-dev liblz4-dev zlib1g-dev
  libboost-dev
  wordnet-base hunspell-en-us
  python3-scipy
  iproute2 procps
  openssl libddsc0debian
  libboost-dev chromium-headless-shell
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install: all ${#packages[@]} packages present"
  exit 0
fi

echo "install: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
