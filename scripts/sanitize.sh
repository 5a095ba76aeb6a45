#!/usr/bin/env bash
# The test suite under AddressSanitizer + UndefinedBehaviorSanitizer (clang 14), built into
# build-sanitize/ (the fuzz targets' build folder, scripts/fuzz.sh: one configuration for both).
#
#   scripts/sanitize.sh [-L REGEX] [-E REGEX]    ctest's label and exclusion filters (default:
#                                                every test; CI runs a subset, docs/RELIABILITY.md)
#
# Any report (a heap error, a leak, undefined behaviour) fails its test: halt_on_error for both
# sanitizers. Leaks inside libraries that are not ours are suppressed by name in
# scripts/lsan_suppressions.txt, each with the reason. The Python package is not built here
# (CMakeLists.txt says why).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
bdir="$root/build-sanitize"
case "${1:-}" in -h|--help) sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"; exit 0 ;; esac

scripts/setup.sh --no-build --with-clang
echo "sanitize: building the libraries and tests into $bdir (log: $bdir/sanitize_build.log)"
mkdir -p "$bdir"
cmake -S . -B "$bdir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 -DFORM2FIT_FUZZ=ON \
  > "$bdir/sanitize_build.log" 2>&1 || { tail -30 "$bdir/sanitize_build.log"; exit 1; }
cmake --build "$bdir" -j"$(nproc)" >> "$bdir/sanitize_build.log" 2>&1 ||
  { grep -E 'error' -A3 "$bdir/sanitize_build.log" | head -40; exit 1; }

export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:detect_stack_use_after_return=0${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
export LSAN_OPTIONS="suppressions=$root/scripts/lsan_suppressions.txt:print_suppressions=0${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
start=$(date +%s)
ctest --test-dir "$bdir" --output-on-failure -j"$(nproc)" "$@"
echo "sanitize: tests passed under ASan + UBSan in $(( $(date +%s) - start )) s"
