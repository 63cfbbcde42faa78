#!/usr/bin/env bash
# Formats gonio's C++ sources with clang-format-14 and the repo's .clang-format (Google style,
# 100 columns). `deploy/format.sh --check` changes nothing and exits non-zero, naming the files,
# when any source is not formatted; the test suite runs that check (ctest -R Format).
set -euo pipefail
cd "$(dirname "$0")/.."
clang_format=${CLANG_FORMAT:-clang-format-14}
mapfile -t files < <(find client proto server storage tests worker -type f \
  \( -name '*.cpp' -o -name '*.h' -o -name '*.cc' \) -not -path '*/corpus/*' | sort)
if [ "${1:-}" = "--check" ]; then
  bad=()
  for f in "${files[@]}"; do
    "$clang_format" --dry-run --Werror "$f" >/dev/null 2>&1 || bad+=("$f")
  done
  if [ ${#bad[@]} -gt 0 ]; then
    echo "deploy/format.sh: ${#bad[@]} of ${#files[@]} files are not formatted (run deploy/format.sh):"
    printf '  %s\n' "${bad[@]}"
    exit 1
  fi
  echo "deploy/format.sh: all ${#files[@]} files formatted"
else
  "$clang_format" -i "${files[@]}"
fi
