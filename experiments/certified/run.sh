#!/usr/bin/env bash
# Issue 33's runs through one scoe-server with a persistent data directory
# (outside the repository), two learners (--train-threads 1) and one
# evaluator, so both arms of a seed train at once. Resumable: it reuses a
# running server on $DATA/port; a restarted server resumes its jobs from
# $DATA, and a resubmitted sweep finds its jobs by id. As each job finishes
# it is fetched, its final agent certified (`scoe certify --threads 1
# --json`, both halves of the split), and its results without model files
# filed under results/<arm>/seed=<S>/.
#
#   usage (from the repository root): experiments/certified/run.sh SWEEP...
#   DATA=/work/exp-data/certified  the server's data directory
#   OUT=out/certified              fetched results with their models
#   BIN=build                      directory with server/, worker/, client/
set -euo pipefail
cd "$(dirname "$0")/../.."
[ $# -gt 0 ] || { echo "usage: experiments/certified/run.sh SWEEP..." >&2; exit 2; }
data=${DATA:-/work/exp-data/certified}
out=${OUT:-out/certified}
bin=${BIN:-build}
res=experiments/certified/results
scoe="$bin/client/scoe"
mkdir -p "$out/logs" "$data" "$res"

addr=""
if [ -s "$data/port" ] && "$scoe" health --server "127.0.0.1:$(cat "$data/port")" --timeout 2 >/dev/null 2>&1; then
  addr="127.0.0.1:$(cat "$data/port")"
  echo "reusing scoe-server on $addr"
else
  rm -f "$data/port"
  "$bin/server/scoe-server" --listen 127.0.0.1:0 --port-file "$data/port" \
    --data-dir "$data" 2>>"$out/logs/server.log" &
  for _ in $(seq 100); do [ -s "$data/port" ] && break; sleep 0.1; done
  [ -s "$data/port" ] || { echo "scoe-server did not start; see $out/logs/server.log" >&2; exit 2; }
  addr="127.0.0.1:$(cat "$data/port")"
  echo "scoe-server on $addr (data in $data)"
  for i in 1 2; do
    "$bin/worker/scoe-worker" --server "$addr" --role learner --train-threads 1 \
      2>>"$out/logs/learner-$i.log" &
  done
  "$bin/worker/scoe-worker" --server "$addr" --role evaluator \
    2>>"$out/logs/evaluator.log" &
fi

# The arm of a job label: "seed=S,curriculum.kind=K[,...]" -> "K" with
# ga named robust; a label without the kind ("seed=S") -> the sweep's name
# without its "certified-" prefix (arm_of LABEL SWEEP_NAME).
arm_of() {
  local kind
  kind=$(sed -n 's/.*curriculum\.kind=\([^,]*\).*/\1/p' <<<"$1")
  case "$kind" in
    ga) echo robust ;;
    "") echo "${2#certified-}" ;;
    *) echo "$kind" ;;
  esac
}

ids=()
declare -A name_of
for sweep in "$@"; do
  id=$("$scoe" sweep submit "$sweep" --server "$addr" | tail -n 1)
  ids+=("$id")
  name_of[$id]=$(sed -n 's/^name: "\(.*\)"$/\1/p' "$sweep")
done
echo "sweeps: ${ids[*]}"

while true; do
  pending=0
  for id in "${ids[@]}"; do
    "$scoe" sweep results "$id" --server "$addr" --out "$out/$id" >/dev/null 2>&1 || pending=1
    for dir in "$out/$id"/*/; do
      [ -s "$dir/summary.txt" ] || continue
      label=$(basename "$dir")
      seed=$(sed -n 's/^seed=\([0-9]*\).*/\1/p' <<<"$label")
      dest="$res/$(arm_of "$label" "${name_of[$id]}")/seed=$seed"
      [ -s "$dest/certify.json" ] && continue
      # A random-mode job's hardest.csv is its header alone: nothing to check.
      hardest=()
      if [ "$(wc -l <"$dir/hardest.csv")" -gt 1 ]; then
        hardest=(--hardest "$dir/hardest.csv")
      fi
      "$scoe" certify --model "$dir/model.pb" "${hardest[@]}" \
        --threads 1 --json >"$dir/certify.json.part"
      mv "$dir/certify.json.part" "$dir/certify.json"
      mkdir -p "$dest"
      find "$dir" -maxdepth 1 -type f ! -name '*.pb' -exec cp {} "$dest/" \;
      echo "$(date -u +%FT%TZ) $label -> $dest"
    done
  done
  [ "$pending" = 0 ] && break
  sleep 60
done
echo "every job done; the server keeps running on $addr (data in $data)"
