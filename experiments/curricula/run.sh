#!/usr/bin/env bash
# Issue 23's runs, in-process: two lanes side by side (one core each), each
# running its arms' jobs seed by seed, certifying each final agent at once
# (one thread) and copying its results (without model files) into results/.
# Resumes: a job whose results/<arm>/seed=S/certify.json exists is skipped; an
# interrupted job runs again from the start. The lanes claim jobs (a
# directory out/<arm>/seed=S.claim), so a lane that has finished its own arms
# goes on with the other lane's remaining seeds.
# accel-regret and sfl also audit and certify during training every 2,500
# episodes (observation only: the same training bytes; audit.csv, worst1.csv
# and the curve's whole-space column come from it), and so does the best
# curriculum on the standard learner (sfl-standard), run after the others.
#   usage (from the repository root): experiments/curricula/run.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")"
build=$(cd "${1:-../../build}" && pwd)
scoe="$build/client/scoe"
observe() {
  case "$1" in
    accel-regret | sfl | *-standard) echo --audit-every 2500 --certify-every 2500 ;;
  esac
}
rm -rf out/*/*.claim
lane() {
  for arm in "$@"; do
    "$scoe" sweep show "$arm.textproto" --specs "out/specs/$arm" >/dev/null
    for seed in 1 2 3 4 5; do
      res="results/$arm/seed=$seed"
      [ -s "$res/certify.json" ] && continue
      mkdir -p "out/$arm"
      mkdir "out/$arm/seed=$seed.claim" 2>/dev/null || continue
      dir="out/$arm/seed=$seed"
      # shellcheck disable=SC2046  # observe prints flags, one word each
      "$scoe" run --config "out/specs/$arm/seed=$seed.textproto" --threads 1 \
        $(observe "$arm") --out "$dir" >"out/$arm/seed=$seed.log" 2>&1
      "$scoe" certify --model "$dir/model.pb" --hardest "$dir/hardest.csv" \
        --threads 1 --json >"$dir/certify.json.part"
      mv "$dir/certify.json.part" "$dir/certify.json"
      mkdir -p "$res"
      find "$dir" -maxdepth 1 -type f ! -name '*.pb' -exec cp {} "$res/" \;
      echo "$(date -u +%FT%TZ) $arm seed $seed done"
    done
  done
}
lane plr-regret accel-regret sfl sfl-standard &
a=$!
lane plr-pvl sfl accel-regret sfl-standard &
b=$!
wait "$a" "$b"
