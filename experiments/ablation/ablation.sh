#!/usr/bin/env bash
# The learner ablation of docs/learning.md: the `fast` preset and the preset
# with each component removed in turn, trained on random valid scenarios
# (`scoe train`), the model saved every $EVERY episodes and each checkpoint
# evaluated on the held-out test set (`scoe eval --count $COUNT --seed 999`).
# Appends one CSV row per (variant, seed, checkpoint) to $OUT:
#   variant,seed,episodes,success_rate,mean_score,mean_gap,train_wall_s
# (train_wall_s: training wall time up to that checkpoint; at the last one,
# the whole `scoe train` process)
# Usage: experiments/ablation/ablation.sh [variant ...]   (default: all)
#   SEEDS="1 2 3" EPISODES=5000 EVERY=1000 COUNT=1000 OUT=out/ablation.csv
#   SCOE_BIN=path/to/scoe (default build/client/scoe) BASE="field: value"
#   NICE=10 EVAL_SEED=999 (the test set; tuning candidates are compared on a
#   validation set, EVAL_SEED=777, so that the test set stays held out)
#   VAL_SEED=777: also evaluate every checkpoint on that validation set and
#   append val_success_rate,val_mean_score,val_mean_gap to each row, so that
#   choices made from an ablation can be made on the validation set while
#   the test-set columns stay held out.
# Runs are niced; wall times are what this machine gave (shared or not).
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${SCOE_BUILD_DIR:-build}
scoe=${SCOE_BIN:-$build/client/scoe}
seeds=${SEEDS:-"1 2 3"}
episodes=${EPISODES:-5000}
every=${EVERY:-1000}
count=${COUNT:-1000}
out=${OUT:-out/ablation.csv}
work=${WORK:-out/ablation}
mkdir -p "$work" "$(dirname "$out")"
header="variant,seed,episodes,success_rate,mean_score,mean_gap,train_wall_s"
[ -z "${VAL_SEED:-}" ] || header="$header,val_success_rate,val_mean_score,val_mean_gap"
[ -s "$out" ] || echo "$header" >"$out"

# variant name -> DqnConfig overrides on top of the fast preset.
declare -A overrides=(
  [fast]=""
  [no-double]="double_dqn: false"
  [no-huber]="huber_delta: 0"
  [no-reward-scale]="reward_scale: 1"
  # n-step returns are not in the fast preset (they lost; see
  # docs/learning.md): this row adds them.
  [plus-nstep3]="n_step: 3"
  [no-dueling]="dueling: false"
  [no-per]="prioritized_replay: false"
  [no-clip]="grad_clip_norm: 0"
  [no-soft-target]="target_tau: 0"
  # Not an ablation: the fast preset with twice the gradient steps per action.
  [train-every-2]="train_every: 2"
  [standard]="STANDARD"
  # Tuning candidates (not ablations): the fast preset with one change.
  [eps-end-0.01]="epsilon_end: 0.01"
  [eps-end-0.02-decay-100k]="epsilon_end: 0.02 epsilon_decay_actions: 100000"
  [gamma-0.99]="gamma: 0.99"
  [lr-0.001]="learning_rate: 0.001"
  [tau-0.01]="target_tau: 0.01"
  [batch-64]="batch_size: 64"
  [train-every-1]="train_every: 1"
  [eps-end-0.2]="epsilon_end: 0.2"
  [same-padding]="network { padding: \"same\" }"
  # Second tuning round (on an idle machine, where a run takes ~90 s).
  [nstep3]="n_step: 3"
  [nstep2]="n_step: 2"
  [train-every-2-lr-half]="train_every: 2 learning_rate: 0.00025"
  [train-every-1-lr-quarter]="train_every: 1 learning_rate: 0.000125"
  [lr-0.00025]="learning_rate: 0.00025"
  [dense-256]="network { dense_units: 256 }"
  [filters-128]="network { filters: 128 }"
  [gamma-0.9]="gamma: 0.9"
  [replay-200k]="replay_capacity: 200000"
  [alpha-0.4]="priority_alpha: 0.4"
  [eps-decay-20k]="epsilon_decay_actions: 20000"
  [eps-end-0.3]="epsilon_end: 0.3"
  [alpha-0.2]="priority_alpha: 0.2"
  [alpha-0.4-eps-end-0.2]="priority_alpha: 0.4 epsilon_end: 0.2"
  [alpha-0.2-gamma-0.9]="priority_alpha: 0.2 gamma: 0.9"
  [alpha-0.2-gamma-0.85]="priority_alpha: 0.2 gamma: 0.85"
  [alpha-0.2-gamma-0.8]="priority_alpha: 0.2 gamma: 0.8"
  [gamma-0.85]="gamma: 0.85"
  # Not a component: the fast preset with the discount of `standard`.
  [gamma-0.95]="gamma: 0.95"
)
variants=("$@")
[ ${#variants[@]} -gt 0 ] || variants=(fast no-double no-huber no-reward-scale no-dueling no-per no-clip no-soft-target plus-nstep3)

for v in "${variants[@]}"; do
  [ -n "${overrides[$v]+x}" ] || { echo "unknown variant $v" >&2; exit 2; }
  # $BASE: overrides every variant shares (e.g. to emulate a preset change
  # with an older binary); the variant's own come last and win.
  printf '%s\n%s\n' "${BASE:-}" "${overrides[$v]}" >"$work/$v.textproto"
  for s in $seeds; do
    model="$work/$v-s$s.pb"
    start=$(date +%s.%N)
    preset=fast
    if [ "${overrides[$v]}" = STANDARD ]; then preset=standard; : >"$work/$v.textproto"; fi
    nice -n "${NICE:-10}" "$scoe" train --preset "$preset" --config "$work/$v.textproto" \
      --episodes "$episodes" --seed "$s" --out "$model" --save-every "$every" \
      --progress-seconds 60 >"$work/$v-s$s.log"
    wall=$(echo "$(date +%s.%N) - $start" | bc)
    for ((e = every; e <= episodes; e += every)); do
      m="$model.$e"
      t=$(sed -n "s|^saved: $m after \([0-9.]*\)s|\1|p" "$work/$v-s$s.log")
      if [ "$e" -eq "$episodes" ]; then m="$model"; t=$wall; fi
      row=$(nice -n "${NICE:-10}" "$scoe" eval --model "$m" --count "$count" --seed "${EVAL_SEED:-999}" --json |
        python3 -c 'import json,sys; r=json.load(sys.stdin); print("%s,%s,%s,%.4f,%.2f,%.2f,%s" % (sys.argv[1], sys.argv[2], sys.argv[3], r["success_rate"], r["mean_score"], r["mean_optimality_gap"], sys.argv[4]))' \
          "$v" "$s" "$e" "$t")
      if [ -n "${VAL_SEED:-}" ]; then
        row="$row,$(nice -n "${NICE:-10}" "$scoe" eval --model "$m" --count "$count" --seed "$VAL_SEED" --json |
          python3 -c 'import json,sys; r=json.load(sys.stdin); print("%.4f,%.2f,%.2f" % (r["success_rate"], r["mean_score"], r["mean_optimality_gap"]))')"
      fi
      echo "$row" >>"$out"
    done
    echo "$v seed $s: $(tail -n 1 "$out")"
  done
done
