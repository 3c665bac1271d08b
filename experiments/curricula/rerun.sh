#!/usr/bin/env bash
# The audit of the arms whose protocol jobs ran without it (issue 23, item
# 3), by rerunning those jobs with --audit-every 2500 --certify-every 2500,
# both observation only. Each rerun must train exactly the committed job; its
# files are compared byte for byte with the committed ones, and only then is
# anything copied (check.txt says what was compared):
# - `robust` and `random`, seeds 1 to 5 (the jobs of ../moonshot-fast10k, not
#   part of this folder's protocol): train.csv, rounds.csv, hardest.csv
#   (without the id column the moonshot's build did not write) and the curve
#   (without its wall-time column and the new whole-space columns) compared
#   with ../moonshot-fast10k/results/mode=M,seed=S/; the curve.csv (with the
#   whole-space columns), audit.csv, worst1.csv and summary.txt are copied to
#   results/reruns/<arm>/seed=S/.
# - `plr-regret` and `plr-pvl`, seeds 3 to 5 (seeds 1 and 2 were audited
#   before, see the README): train.csv, rounds.csv, hardest.csv, buffer.csv
#   and the curve compared with results/<arm>/seed=S/; audit.csv and
#   worst1.csv are added there.
# Resumes: a job with a check.txt is skipped; a finished rerun (summary.txt)
# is checked again, not run again. Two lanes (one core each).
#   usage (from the repository root): experiments/curricula/rerun.sh BUILD_DIR
set -euo pipefail
cd "$(dirname "$0")"
build=$(cd "${1:?usage: rerun.sh BUILD_DIR}" && pwd)
scoe="$build/client/scoe"
ref=../moonshot-fast10k/results
"$scoe" sweep show ../moonshot-fast10k/moonshot-fast10k.textproto --specs out/specs/moonshot >/dev/null
for arm in plr-regret plr-pvl; do
  "$scoe" sweep show "$arm.textproto" --specs "out/specs/$arm" >/dev/null
done

# same FILE_A FILE_B: byte-identical, else a message naming the job and exit.
same() {
  cmp -s "$1" "$2" || { echo "$job: $3 differs from the committed job" >&2; exit 1; }
}

# rerun ARM SEED SPEC: runs (or finds) the rerun in out/reruns/ARM/seed=S.
rerun() {
  local dir="out/reruns/$1/seed=$2"
  mkdir -p "out/reruns/$1"
  [ -s "$dir/summary.txt" ] ||
    "$scoe" run --config "$3" --threads 1 \
      --audit-every 2500 --certify-every 2500 --out "$dir" >"$dir.log" 2>&1
}

reference() {  # ARM SEED: robust or random against the moonshot's job
  local arm=$1 seed=$2 mode
  mode=$([ "$arm" = robust ] && echo scoe || echo random)
  job="mode=$mode,seed=$seed"
  local res="results/reruns/$arm/seed=$seed" dir="out/reruns/$arm/seed=$seed"
  [ -s "$res/check.txt" ] && return
  rerun "$arm" "$seed" "out/specs/moonshot/$job.textproto"
  local check="compared with $ref/$job:" f n
  for f in train.csv rounds.csv; do
    [ -f "$ref/$job/$f" ] || continue
    same "$ref/$job/$f" "$dir/$f" "$f"
    check="$check $f"
  done
  # hardest.csv: the moonshot's build wrote it before the scenario ids (a
  # last column, id) existed; compared without that column.
  same "$ref/$job/hardest.csv" <(sed -e '1s/,id$//' -e '2,$s/,[0-9]*$//' "$dir/hardest.csv") \
    "hardest.csv (its id column aside)"
  check="$check hardest.csv (without its new id column)"
  n=$(head -n 1 "$ref/$job/curve.csv" | tr , '\n' | wc -l)
  same <(cut -d, -f1,3-"$n" "$ref/$job/curve.csv") <(cut -d, -f1,3-"$n" "$dir/curve.csv") curve.csv
  mkdir -p "$res"
  cp "$dir/curve.csv" "$dir/audit.csv" "$dir/summary.txt" "$res/"
  [ -f "$dir/worst1.csv" ] && cp "$dir/worst1.csv" "$res/"
  echo "$check curve.csv (columns 1 and 3-$n): identical" >"$res/check.txt"
  echo "$(date -u +%FT%TZ) rerun $arm seed $seed done"
}

plr() {  # ARM SEED: a PLR arm's protocol job, audited in its own folder
  local arm=$1 seed=$2 f n
  job="$arm seed $seed"
  local res="results/$arm/seed=$seed" dir="out/reruns/$arm/seed=$seed"
  [ -s "$res/check.txt" ] && return
  rerun "$arm" "$seed" "out/specs/$arm/seed=$seed.textproto"
  for f in train.csv rounds.csv hardest.csv buffer.csv; do
    same "$res/$f" "$dir/$f" "$f"
  done
  n=$(head -n 1 "$res/curve.csv" | tr , '\n' | wc -l)
  same <(cut -d, -f1,3-"$n" "$res/curve.csv") <(cut -d, -f1,3-"$n" "$dir/curve.csv") curve.csv
  cp "$dir/audit.csv" "$dir/worst1.csv" "$res/"
  echo "rerun with --audit-every 2500 --certify-every 2500, compared with this folder:" \
    "train.csv rounds.csv hardest.csv buffer.csv curve.csv (columns 1 and 3-$n): identical;" \
    "audit.csv and worst1.csv are the rerun's" >"$res/check.txt"
  echo "$(date -u +%FT%TZ) rerun $arm seed $seed done"
}

# The lanes claim jobs (out/reruns/ARM/seed=S.claim), as run.sh's do.
rm -rf out/reruns/*/*.claim
lane() {
  local arm seed
  for arm in robust random plr-regret plr-pvl; do
    for seed in 1 2 3 4 5; do
      case "$arm" in plr-*) [ "$seed" -ge 3 ] || continue ;; esac
      mkdir -p "out/reruns/$arm"
      mkdir "out/reruns/$arm/seed=$seed.claim" 2>/dev/null || continue
      case "$arm" in
        plr-*) plr "$arm" "$seed" ;;
        *) reference "$arm" "$seed" ;;
      esac
    done
  done
}
lane &
a=$!
lane &
b=$!
status=0
wait "$a" || status=1
wait "$b" || status=1
exit "$status"
