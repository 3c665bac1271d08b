#!/usr/bin/env bash
# Installs what is missing, then configures and builds:
#   scripts/build.sh             everything (libraries, binaries, tests,
#       benchmarks, the Python modules) into build/ (or $SCOE_BUILD_DIR),
#       with every package of `scripts/install-deps.sh --tests`: what
#       scripts/test.sh runs;
#   scripts/build.sh --binaries  only scoe, scoe-server and scoe-worker, with
#       the packages of `scripts/install-deps.sh --runtime`, into build/main
#       (or $SCOE_BUILD_DIR/main, a cache of its own, so it never changes the
#       full build's options): a unity build without tests, benchmarks or
#       Python, as deploy/Dockerfile builds the image's; what scripts/main.sh
#       runs.
# $SCOE_CMAKE_ARGS is added to either configure line.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${SCOE_BUILD_DIR:-build}
case "${1:-}" in
  "")
    scripts/install-deps.sh --tests
    cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release ${SCOE_CMAKE_ARGS:-} >/dev/null
    cmake --build "$build" -j"$(nproc)"
    ;;
  --binaries)
    scripts/install-deps.sh --runtime
    cmake -S . -B "$build/main" -DCMAKE_BUILD_TYPE=Release \
      -DSCOE_BUILD_TESTS=OFF -DSCOE_BUILD_BENCHMARKS=OFF \
      -DSCOE_BUILD_PYTHON_CLIENT=OFF -DSCOE_BUILD_PYTHON_ENV=OFF \
      -DCMAKE_UNITY_BUILD=ON ${SCOE_CMAKE_ARGS:-} >/dev/null
    cmake --build "$build/main" -j"$(nproc)" --target scoe scoe-server scoe-worker
    ;;
  *)
    echo "usage: scripts/build.sh [--binaries] (got '$1')" >&2
    exit 2
    ;;
esac
