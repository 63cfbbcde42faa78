#!/usr/bin/env bash
# The whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer (issue 13), with g++:
#
#   deploy/sanitize.sh [--build-dir DIR] [--jobs N] [--no-build] [--target T]... [--time-scale S]
#                      [CTEST ARGS...]
#
# configures DIR (default build-asan) with -fsanitize=address,undefined -fno-omit-frame-pointer
# (a UBSan finding aborts its test: -fno-sanitize-recover), builds everything (or only the
# --target's, for a quick look at a few test binaries) and runs ctest with
# the given arguments (e.g. `-L unit`, `-R Harden`); with none, the whole suite but label fuzz
# (those targets are their own ASan + UBSan build, deploy/fuzz.sh). Leaks are reported
# (LeakSanitizer) and fail the test. The Python module's tests run in a second ctest pass with
# the ASan runtime preloaded into Debian's python3 (an uninstrumented interpreter loading an
# instrumented module needs it first), leak checks off there (the interpreter's own). Several
# times slower than the plain build; not part of CI. So every test's CTest timeout is multiplied
# by S (default 4; a configure option, GONIO_TEST_TIME_SCALE) and the tests' own deadlines for
# polls, processes and RPCs by the same S (the environment variable GONIO_TEST_TIME_SCALE, read
# by tests/common/time_scale.h); no assertion on a result changes. Exit status: ctest's.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build_dir="$root/build-asan"
jobs="$(nproc)"
build=1
targets=()
time_scale=4
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build_dir="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --no-build) build=0; shift ;;
    --target) targets+=(--target "$2"); shift 2 ;;
    --time-scale) time_scale="$2"; shift 2 ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) break ;;
  esac
done
ctest_args=("$@")
[ ${#ctest_args[@]} -gt 0 ] || ctest_args=(-LE fuzz)

flags="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined"
if [ "$build" = 1 ]; then
  launcher=()
  if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
  cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}" \
    -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DGONIO_TEST_TIME_SCALE="$time_scale"
  cmake --build "$build_dir" -j"$jobs" "${targets[@]}"
fi

# halt_on_error: the first report ends the process (and fails its test); detect_leaks: LSan.
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:abort_on_error=0:detect_stack_use_after_return=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# Third-party caches that live until exit (each argued in the file).
export LSAN_OPTIONS="suppressions=$root/deploy/lsan.supp:print_suppressions=0"
export GONIO_TEST_TIME_SCALE="$time_scale"
status=0
filtered=0
for a in "${ctest_args[@]}"; do
  case "$a" in -R|-E|--tests-regex|--exclude-regex) filtered=1 ;; esac
done
if [ "$filtered" = 1 ]; then
  # The caller chose the tests (a Python one among them would need the preload below).
  ctest --test-dir "$build_dir" --output-on-failure -j"$jobs" "${ctest_args[@]}" || status=$?
  exit $status
fi
ctest --test-dir "$build_dir" --output-on-failure -j"$jobs" -E '^python_' "${ctest_args[@]}" \
  || status=$?
preload="$(g++ -print-file-name=libasan.so) $(g++ -print-file-name=libubsan.so)"
LD_PRELOAD="$preload" ASAN_OPTIONS="detect_leaks=0:halt_on_error=1" \
  ctest --test-dir "$build_dir" --output-on-failure -j"$jobs" -R '^python_' "${ctest_args[@]}" \
  || status=$?
exit $status
