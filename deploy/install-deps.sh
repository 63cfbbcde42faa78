#!/usr/bin/env bash
# Installs every Debian 12 package gonio's build, tests and tools need. Idempotent: packages that
# are already installed are skipped, and nothing is fetched when nothing is missing.
set -euo pipefail

packages=(
  build-essential cmake pkg-config ca-certificates
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libembree-dev libtbb-dev
  libsqlite3-dev sqlite3
  libspdlog-dev libfmt-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libpng-dev zlib1g-dev libssl-dev
  # deploy/ recipes and their tests (issue 14): systemd-analyze, YAML for the manifests' check,
  # network namespaces.
  systemd python3 python3-yaml iproute2
  libcairo2-dev fonts-dejavu-core libpugixml-dev
  # deploy/format.sh and its check in the suite.
  clang-format-14
  # deploy/fuzz.sh and the Fuzz.* tests (issue 13): clang with libFuzzer and the ASan/UBSan
  # runtimes (libclang_rt.fuzzer, .asan, .ubsan_standalone).
  clang-14 libclang-rt-14-dev
  libopenexr-dev
  # the coordinator's /metrics page (issue 13): HTTP server (prometheus-cpp is not in Debian 12).
  libcpp-httplib-dev
  # exports and fits (issue 11): Ceres and NLopt solvers; Eigen for the design's surface fits.
  libceres-dev libnlopt-cxx-dev libeigen3-dev
  # the Python module (issue 12), built and tested with Debian's python3.
  pybind11-dev python3-dev python3-numpy python3-matplotlib python3-protobuf python3-pytest
  # its chi-square test of sample against pdf (scipy.stats.chi2).
  python3-scipy
  # the coordinator's web dashboard (issue 15): HTTP server, three.js (embedded at build time);
  # its test: Chromium headless, JSON in the test, node for puppeteer-core (tests/dashboard).
  libcpp-httplib-dev libjs-three chromium nlohmann-json3-dev nodejs
)
# npm comes with NodeSource's nodejs; Debian's nodejs needs Debian's npm beside it.
command -v npm >/dev/null 2>&1 || packages+=(npm)
# Only the one-node Slurm test needs these. munge's post-install script runs `su munge`, which
# fails where an unprivileged user cannot run /bin/sh (a chroot whose root directory is 0700);
# that must not stop the build, so they are installed apart and a failure is reported, not fatal
# (the Slurm test then says why it skips).
optional=(slurm-wlm munge)

missing_of() {
  local p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || echo "$p"
  done
}
mapfile -t missing < <(missing_of "${packages[@]}")
mapfile -t missing_optional < <(missing_of "${optional[@]}")

if [ ${#missing[@]} -eq 0 ] && [ ${#missing_optional[@]} -eq 0 ]; then
  echo "deploy/install-deps.sh: all $((${#packages[@]} + ${#optional[@]})) packages present"
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
if [ ${#missing[@]} -gt 0 ]; then
  echo "deploy/install-deps.sh: installing ${missing[*]}"
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
if [ ${#missing_optional[@]} -gt 0 ]; then
  echo "deploy/install-deps.sh: installing ${missing_optional[*]} (for the Slurm test)"
  $SUDO apt-get install -y -q --no-install-recommends "${missing_optional[@]}" \
    || echo "deploy/install-deps.sh: ${missing_optional[*]} did not install cleanly; the Slurm test will skip"
fi
