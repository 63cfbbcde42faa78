#!/usr/bin/env bash
# Installs what is missing (deploy/install-deps.sh), then configures and builds gonio into build/.
# Usage: deploy/build.sh [extra cmake configure args]
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@"
cmake --build build -j"$(nproc)"
