#!/usr/bin/env bash
# Configure (Release) and build if needed, a short fuzz smoke run of the input readers
# (scripts/fuzz.sh), then the whole test suite with ctest (whose summary closes the output).
# Usage: bash scripts/run-tests.sh [BUILD_DIR]   (default: build)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
jobs=$(nproc 2>/dev/null || echo 2)
[ -f "$build/CMakeCache.txt" ] || cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j "$jobs"
# Fuzz smoke run: each reader's libFuzzer target (five) for 30 s from the committed corpus
# (clang build in build-fuzz/; fails on any crash). JOINTSCAN_FUZZ_SECONDS=0 skips it.
fuzz_seconds=${JOINTSCAN_FUZZ_SECONDS:-30}
if [ "$fuzz_seconds" -gt 0 ]; then bash scripts/fuzz.sh "$fuzz_seconds"; fi
ctest --test-dir "$build" --output-on-failure -j "$jobs"
