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
  # network namespaces, a one-node Slurm.
  systemd python3 python3-yaml iproute2 slurm-wlm munge
  libcairo2-dev fonts-dejavu-core libpugixml-dev
  libopenexr-dev
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "deploy/install-deps.sh: all ${#packages[@]} packages present"
  exit 0
fi

echo "deploy/install-deps.sh: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
