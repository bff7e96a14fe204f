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
  libqhull-dev
  libboost-graph-dev
  liburdfdom-dev liburdfdom-tools libmujoco-dev
  libpng-dev chromium
)
# npm for report.html's three.js (pipeline/viewer); a Node.js that brings its own npm is kept.
command -v npm >/dev/null || packages+=(npm)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup-deps: all Debian packages already installed"
else
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO=sudo
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
# three.js at the version pipeline/viewer/package-lock.json pins (inlined into report.html).
viewer="$(dirname "$0")/../pipeline/viewer"
[ -f "$viewer/node_modules/three/build/three.module.min.js" ] || npm ci --prefix "$viewer" --no-audit --no-fund
