#!/usr/bin/env bash
# Install jointscan's build and test dependencies from Debian 12 packages.
# Idempotent and non-interactive; run as root (or with sudo).
set -euo pipefail
packages=(
  build-essential cmake g++ pkg-config git
  libeigen3-dev libceres-dev libflann-dev libpcl-dev libopenmesh-dev
  nlohmann-json3-dev liburdfdom-dev
  libgtest-dev googletest libbenchmark-dev
  clang libclang-rt-14-dev
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup-deps: all dependencies already installed"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
