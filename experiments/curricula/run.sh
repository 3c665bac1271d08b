#!/usr/bin/env bash
# Issue 23's runs, in-process: two lanes side by side (one core each), each
# running its arms' jobs seed by seed, certifying each final agent at once
# (one thread) and copying its results (without model files) into results/.
# Resumes: a job whose results/<arm>/seed=S/certify.json exists is skipped; an
# interrupted job runs again from the start.
#   usage (from the repository root): experiments/curricula/run.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")"
build=$(cd "${1:-../../build}" && pwd)
scoe="$build/client/scoe"
lane() {
  for arm in "$@"; do
    "$scoe" sweep show "$arm.textproto" --specs "out/specs/$arm" >/dev/null
    for seed in 1 2 3 4 5; do
      res="results/$arm/seed=$seed"
      [ -s "$res/certify.json" ] && continue
      dir="out/$arm/seed=$seed"
      mkdir -p "out/$arm"
      "$scoe" run --config "out/specs/$arm/seed=$seed.textproto" --threads 1 \
        --out "$dir" >"out/$arm/seed=$seed.log" 2>&1
      "$scoe" certify --model "$dir/model.pb" --hardest "$dir/hardest.csv" \
        --threads 1 --json >"$dir/certify.json.part"
      mv "$dir/certify.json.part" "$dir/certify.json"
      mkdir -p "$res"
      find "$dir" -maxdepth 1 -type f ! -name '*.pb' -exec cp {} "$res/" \;
      echo "$(date -u +%FT%TZ) $arm seed $seed done"
    done
  done
}
lane plr-regret accel-regret &
a=$!
lane plr-pvl sfl &
b=$!
wait "$a" "$b"
