#!/usr/bin/env bash
# Installs what is missing, then configures and builds everything into build/
# (or $SCOE_BUILD_DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
build=${SCOE_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release ${SCOE_CMAKE_ARGS:-} >/dev/null
cmake --build "$build" -j"$(nproc)"
