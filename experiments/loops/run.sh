#!/usr/bin/env bash
# Issue 23 item 2's runs, in-process, one lane (one core): each job with
# `scoe run --config --threads 1`, its final agent certified at once (one
# thread), its results (without model files) copied into results/.
#   experiments/loops/run.sh screen [BUILD_DIR]  the screen (screen.textproto):
#       results/screen/dqn.loop_rule=R,seed=101/
#   experiments/loops/run.sh RULE [BUILD_DIR]    RULE mark, cut or explore: the arms
#       robust-RULE and random-RULE, seed by seed (robust first), into
#       results/<arm>/seed=S/
# The binary is copied to out/bin/ first, so a rebuild cannot swap it in the
# middle of the runs. Resumes: a job whose certify.json is in results/ is
# skipped; an interrupted job runs again from the start.
set -euo pipefail
cd "$(dirname "$0")"
what=${1:?usage: run.sh screen|mark|cut|explore [BUILD_DIR]}
build=$(cd "${2:-../../build}" && pwd)
mkdir -p out/bin
cp "$build/client/scoe" out/bin/scoe.new
mv out/bin/scoe.new out/bin/scoe
scoe=$(pwd)/out/bin/scoe

# job SWEEP LABEL RESULTS: runs out/specs/SWEEP/LABEL.textproto.
job() {
  local sweep=$1 label=$2 res=$3
  [ -s "$res/certify.json" ] && return 0
  local dir="out/$sweep/$label"
  mkdir -p "out/$sweep"
  echo "$(date -u +%FT%TZ) $sweep $label start"
  "$scoe" run --config "out/specs/$sweep/$label.textproto" --threads 1 \
    --out "$dir" >"out/$sweep/$label.log" 2>&1
  "$scoe" certify --model "$dir/model.pb" --hardest "$dir/hardest.csv" \
    --threads 1 --json >"$dir/certify.json.part"
  mv "$dir/certify.json.part" "$dir/certify.json"
  mkdir -p "$res"
  find "$dir" -maxdepth 1 -type f ! -name '*.pb' -exec cp {} "$res/" \;
  echo "$(date -u +%FT%TZ) $sweep $label done"
}

specs() { "$scoe" sweep show "$1.textproto" --specs "out/specs/$1" >/dev/null; }

case "$what" in
  screen)
    specs screen
    for rule in off mark cut explore; do
      label="dqn.loop_rule=$rule,seed=101"
      job screen "$label" "results/screen/$label"
    done
    ;;
  mark | cut | explore)
    specs "robust-$what"
    specs "random-$what"
    for seed in 1 2 3 4 5; do
      for arm in "robust-$what" "random-$what"; do
        job "$arm" "seed=$seed" "results/$arm/seed=$seed"
      done
    done
    ;;
  *)
    echo "run.sh: unknown '$what' (allowed: screen, mark, cut, explore)" >&2
    exit 2
    ;;
esac
