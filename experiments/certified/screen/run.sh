#!/usr/bin/env bash
# The screens of README.md, one job at a time on one core: each job of the
# arms' sweep files (<arm>.textproto; by default base and munchausen, issue
# 33 item 3) run in-process (`scoe run --config --threads 1`), its final
# agent certified at once (one thread), its results without model files
# copied into results/<arm>/seed=S/. Order: seed 1 of each arm in the order
# given, then seed 2, ... A job whose certify.json is in results/ is
# skipped; an interrupted one runs again from the start.
#   experiments/certified/screen/run.sh [BUILD_DIR [ARM ...]]
set -euo pipefail
cd "$(dirname "$0")"
build=$(cd "${1:-../../../build}" && pwd)
shift $(($# > 0 ? 1 : 0))
arms=("$@")
[ ${#arms[@]} -gt 0 ] || arms=(base munchausen)
mkdir -p out/bin
cp "$build/client/scoe" out/bin/scoe.new && mv out/bin/scoe.new out/bin/scoe
scoe=$(pwd)/out/bin/scoe
for arm in "${arms[@]}"; do
  "$scoe" sweep show "$arm.textproto" --specs "out/specs/$arm" >/dev/null
done
for seed in 1 2 3; do
  for arm in "${arms[@]}"; do
    res="results/$arm/seed=$seed" dir="out/$arm/seed=$seed"
    [ -s "$res/certify.json" ] && continue
    mkdir -p "out/$arm" "$res"
    echo "$(date -u +%FT%TZ) $arm seed $seed start"
    "$scoe" run --config "out/specs/$arm/seed=$seed.textproto" --threads 1 \
      --out "$dir" >"out/$arm/seed=$seed.log" 2>&1
    "$scoe" certify --model "$dir/model.pb" --threads 1 --json \
      >"$dir/certify.json.part"
    mv "$dir/certify.json.part" "$dir/certify.json"
    find "$dir" -maxdepth 1 -type f ! -name '*.pb' -exec cp {} "$res/" \;
    echo "$(date -u +%FT%TZ) $arm seed $seed done"
  done
done
