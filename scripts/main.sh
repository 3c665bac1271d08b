#!/usr/bin/env bash
# The main job: installs what is missing, builds, then runs SCoE and the random
# baseline with the `quick` preset over 3 seeds in this process and prints the
# comparison table. Results go to ${SCOE_OUT:-out/quick-compare}.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
build=${SCOE_BUILD_DIR:-build}
out=${SCOE_OUT:-out/quick-compare}
"$build/client/scoe" compare --preset quick --seeds "${SCOE_SEEDS:-1,2,3}" --out "$out"
