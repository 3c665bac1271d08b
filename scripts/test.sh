#!/usr/bin/env bash
# The test command: installs what is missing (everything the suite needs,
# `scripts/install-deps.sh --tests`), builds everything, runs the whole suite.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
build=${SCOE_BUILD_DIR:-build}
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" --timeout 600
