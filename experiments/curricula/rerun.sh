#!/usr/bin/env bash
# The reference arms' audit (issue 23, item 3): seeds 1 and 2 of `robust`
# and `random` (the jobs of ../moonshot-fast10k, not part of this folder's
# protocol) run again with --audit-every 2500 --certify-every 2500, both
# observation only. Each rerun must train exactly the committed job: its
# train.csv, hardest.csv and rounds.csv and its curve (without the wall-time
# column and the new whole-space columns) are compared byte for byte with
# ../moonshot-fast10k/results/mode=M,seed=S/; only then are its curve.csv
# (with the whole-space columns), audit.csv, worst1.csv and summary.txt
# copied to results/reruns/<arm>/seed=S/ (check.txt says what was compared).
#   usage (from the repository root): experiments/curricula/rerun.sh BUILD_DIR
set -euo pipefail
cd "$(dirname "$0")"
build=$(cd "${1:?usage: rerun.sh BUILD_DIR}" && pwd)
scoe="$build/client/scoe"
ref=../moonshot-fast10k/results
"$scoe" sweep show ../moonshot-fast10k/moonshot-fast10k.textproto --specs out/specs/moonshot >/dev/null
for seed in 1 2; do
  for arm in robust random; do
    mode=$([ "$arm" = robust ] && echo scoe || echo random)
    job="mode=$mode,seed=$seed"
    res="results/reruns/$arm/seed=$seed"
    [ -s "$res/check.txt" ] && continue
    dir="out/reruns/$arm/seed=$seed"
    mkdir -p "out/reruns/$arm"
    # A finished rerun (summary.txt) is checked again, not run again.
    [ -s "$dir/summary.txt" ] ||
      "$scoe" run --config "out/specs/moonshot/$job.textproto" --threads 1 \
        --audit-every 2500 --certify-every 2500 --out "$dir" >"$dir.log" 2>&1
    check="compared with $ref/$job:"
    for f in train.csv rounds.csv; do
      [ -f "$ref/$job/$f" ] || continue
      cmp -s "$ref/$job/$f" "$dir/$f" || { echo "$arm seed $seed: $f differs" >&2; exit 1; }
      check="$check $f"
    done
    # hardest.csv: the moonshot's build wrote it before the scenario ids
    # (a last column, id) existed; compared without that column.
    cmp -s "$ref/$job/hardest.csv" <(sed -e '1s/,id$//' -e '2,$s/,[0-9]*$//' "$dir/hardest.csv") ||
      { echo "$arm seed $seed: hardest.csv differs (its id column aside)" >&2; exit 1; }
    check="$check hardest.csv (without its new id column)"
    n=$(head -n 1 "$ref/$job/curve.csv" | tr , '\n' | wc -l)
    cmp -s <(cut -d, -f1,3-"$n" "$ref/$job/curve.csv") <(cut -d, -f1,3-"$n" "$dir/curve.csv") ||
      { echo "$arm seed $seed: curve.csv differs" >&2; exit 1; }
    mkdir -p "$res"
    cp "$dir/curve.csv" "$dir/audit.csv" "$dir/summary.txt" "$res/"
    [ -f "$dir/worst1.csv" ] && cp "$dir/worst1.csv" "$res/"
    echo "$check curve.csv (columns 1 and 3-$n): identical" >"$res/check.txt"
    echo "$(date -u +%FT%TZ) rerun $arm seed $seed done"
  done
done
