#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (in build-fuzz/) and runs each for SECONDS, starting
# from the committed seed corpus (tests/fuzz/corpus/<reader>/). Fails on the first crash, leak,
# timeout (> 10 s for one input) or allocation over 2 GB; the input that did it is written to
# build-fuzz/fuzz-artifacts/. New inputs the fuzzer finds go to build-fuzz/fuzz-corpus/, never
# into the committed corpus. See docs/robustness.md.
# Usage: bash scripts/fuzz.sh [SECONDS] [ply|pose|object|urdf|report ...]   (default: 60, all readers)
#   FUZZ_BUILD_DIR=DIR   build folder (default build-fuzz)
#   FUZZ_ARGS="..."      extra libFuzzer options (e.g. -jobs=2, -max_len=4096)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
[ $# -gt 0 ] && shift
readers=("$@")
[ ${#readers[@]} -gt 0 ] || readers=(ply pose object urdf report)
build=${FUZZ_BUILD_DIR:-build-fuzz}
jobs=$(nproc 2>/dev/null || echo 2)

command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found (bash scripts/setup-deps.sh installs it)" >&2; exit 2; }
if [ ! -f "$build/CMakeCache.txt" ]; then
  launcher=()
  command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  CC=clang CXX=clang++ cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DJOINTSCAN_FUZZ=ON \
    -DJOINTSCAN_BUILD_TESTS=OFF -DJOINTSCAN_BUILD_BENCHMARKS=OFF "${launcher[@]}" >/dev/null
fi
targets=()
for r in "${readers[@]}"; do targets+=("fuzz_$r"); done
cmake --build "$build" -j "$jobs" --target "${targets[@]}"

mkdir -p "$build/fuzz-artifacts"
for r in "${readers[@]}"; do
  work="$build/fuzz-corpus/$r"
  mkdir -p "$work"
  dict=()
  [ -f "tests/fuzz/$r.dict" ] && dict=(-dict="tests/fuzz/$r.dict")
  echo "fuzz.sh: fuzz_$r for ${seconds} s"
  # shellcheck disable=SC2086
  if ! "$build/tests/fuzz/fuzz_$r" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
       -print_final_stats=1 "${dict[@]}" -artifact_prefix="$build/fuzz-artifacts/$r-" ${FUZZ_ARGS:-} \
       "$work" "tests/fuzz/corpus/$r" > "$build/fuzz-$r.log" 2>&1; then
    tail -n 60 "$build/fuzz-$r.log" >&2
    echo "fuzz.sh: fuzz_$r FAILED (log: $build/fuzz-$r.log, input: $build/fuzz-artifacts/$r-*)" >&2
    exit 1
  fi
  grep -E "^#[0-9]+[[:space:]]+DONE|stat::number_of_executed_units|stat::peak_rss_mb" "$build/fuzz-$r.log" | sed "s/^/  /"
done
echo "fuzz.sh: no crash in ${readers[*]}"
