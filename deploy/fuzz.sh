#!/usr/bin/env bash
# Builds gonio's libFuzzer targets with clang (tests/fuzz, issue 13) and runs them.
#
#   deploy/fuzz.sh [--seconds N] [--build-dir DIR] [--jobs N] [--build-only | --no-build]
#                  [TARGET...]
#
# TARGET is material, plan, capture_tree or database (default: all four, one after another).
# The build is a CMake project of its own in DIR (default build-fuzz): clang++-14, only gonio's
# proto and storage libraries and the targets, with -fsanitize=fuzzer,address,undefined. Each
# target runs N seconds (default 60) from the committed seeds in tests/fuzz/corpus/TARGET (and
# the material presets) plus what earlier runs found (DIR/corpus/TARGET, kept between runs); a
# crash, leak, sanitizer report or violated invariant exits non-zero and leaves the input in
# DIR/artifacts/, which `DIR/bin/TARGET_fuzz FILE` replays.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seconds=60
build_dir="$root/build-fuzz"
jobs="$(nproc)"
build=1
run=1
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --build-dir) build_dir="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --build-only) run=0; shift ;;
    --no-build) build=0; shift ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    material|plan|capture_tree|database) targets+=("$1"); shift ;;
    *) echo "deploy/fuzz.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[ ${#targets[@]} -gt 0 ] || targets=(material plan capture_tree database)

if [ "$build" = 1 ]; then
  cxx="$(command -v clang++-14 || true)"
  if [ -z "$cxx" ]; then
    echo "deploy/fuzz.sh: clang++-14 not found; deploy/install-deps.sh installs clang-14 and" \
         "libclang-rt-14-dev" >&2
    exit 1
  fi
  launcher=()
  if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
  start=$(date +%s)
  if [ ! -f "$build_dir/CMakeCache.txt" ]; then
    mkdir -p "$build_dir"
    cmake -S "$root/tests/fuzz" -B "$build_dir" -DCMAKE_CXX_COMPILER="$cxx" \
      -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}" > "$build_dir/configure.log" 2>&1 || {
      cat "$build_dir/configure.log" >&2
      exit 1
    }
  fi
  cmake --build "$build_dir" -j"$jobs" --target "${targets[@]/%/_fuzz}"
  echo "deploy/fuzz.sh: built ${targets[*]} in $(($(date +%s) - start)) s"
fi
[ "$run" = 1 ] || exit 0

status=0
for t in "${targets[@]}"; do
  bin="$build_dir/bin/${t}_fuzz"
  if [ ! -x "$bin" ]; then
    echo "deploy/fuzz.sh: $bin is not built (run without --no-build)" >&2
    exit 1
  fi
  work="$build_dir/corpus/$t"
  artifacts="$build_dir/artifacts"
  mkdir -p "$work" "$artifacts"
  seeds=("$root/tests/fuzz/corpus/$t")
  max_len=4096
  case "$t" in
    material) seeds+=("$root/client/presets") ;;
    capture_tree) max_len=32768 ;;
    database) max_len=131072 ;;
  esac
  echo "deploy/fuzz.sh: $t for $seconds s"
  # A UBSan report aborts (the build has -fno-sanitize-recover); leaks are reported at exit of
  # each input's run by LeakSanitizer (libFuzzer's -detect_leaks, on by default).
  if ! UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      ASAN_OPTIONS=abort_on_error=0:detect_leaks=1 \
      TMPDIR="${TMPDIR:-/tmp}" \
      "$bin" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=2048 -max_len="$max_len" \
        -print_final_stats=1 -artifact_prefix="$artifacts/$t-" "$work" "${seeds[@]}" \
        > "$build_dir/$t.log" 2>&1; then
    status=1
    tail -n 60 "$build_dir/$t.log"
    echo "deploy/fuzz.sh: $t FAILED; the input is in $artifacts/ (replay: $bin FILE)" >&2
  else
    grep -E "^(Done|stat::number_of_executed_units|stat::peak_rss_mb)" "$build_dir/$t.log" || true
    echo "deploy/fuzz.sh: $t ran $seconds s with no crash, leak or sanitizer report" \
         "(corpus: $(ls "$work" | wc -l) found + seeds)"
  fi
done
exit $status
