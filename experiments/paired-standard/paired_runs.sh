#!/usr/bin/env bash
# SCoE against the random baseline over seeds, through a scoe-server with a
# persistent data directory, one pair (scoe, random) of the same seed at a
# time, so that pairs finish (and can be committed) one after the other.
# Resumable: it reuses a running server on $DATA/port, remembers every
# submitted job in $OUT/jobs.txt and watches it again instead of submitting
# it twice (the server resumes its jobs from $DATA after a restart), and
# skips a job whose results directory is complete.
#
# Usage: experiments/paired-standard/paired_runs.sh PRESET SEED...
#   OUT=out/paired-PRESET   results: $OUT/mode=<mode>,seed=<seed>/ (scoe results)
#   DATA=$OUT/data          the server's data directory
#   BIN=build               directory with server/, worker/, client/
#   NICE=19                 niceness of the server and the workers
#   EVALUATORS=1            evaluator workers (plus one learner)
set -euo pipefail
cd "$(dirname "$0")/../.."
preset=${1:?usage: experiments/paired-standard/paired_runs.sh PRESET SEED...}
shift
[ $# -gt 0 ] || { echo "usage: experiments/paired-standard/paired_runs.sh PRESET SEED..." >&2; exit 2; }
out=${OUT:-out/paired-$preset}
data=${DATA:-$out/data}
bin=${BIN:-build}
nice=${NICE:-19}
mkdir -p "$out/logs" "$data"
touch "$out/jobs.txt"
scoe="$bin/client/scoe"

addr=""
if [ -s "$data/port" ] && "$scoe" health --server "127.0.0.1:$(cat "$data/port")" --timeout 2 >/dev/null 2>&1; then
  addr="127.0.0.1:$(cat "$data/port")"
  echo "reusing scoe-server on $addr"
else
  rm -f "$data/port"
  nice -n "$nice" "$bin/server/scoe-server" --listen 127.0.0.1:0 --port-file "$data/port" \
    --data-dir "$data" 2>>"$out/logs/server.log" &
  for _ in $(seq 100); do [ -s "$data/port" ] && break; sleep 0.1; done
  [ -s "$data/port" ] || { echo "scoe-server did not start; see $out/logs/server.log" >&2; exit 2; }
  addr="127.0.0.1:$(cat "$data/port")"
  echo "scoe-server on $addr (data in $data)"
  nice -n "$nice" "$bin/worker/scoe-worker" --server "$addr" --role learner \
    2>>"$out/logs/learner.log" &
  for i in $(seq "${EVALUATORS:-1}"); do
    nice -n "$nice" "$bin/worker/scoe-worker" --server "$addr" --role evaluator \
      2>>"$out/logs/evaluator-$i.log" &
  done
fi

# job_for MODE SEED: the job id of that run, submitting it if it is new.
job_for() {
  local name="$preset-$1-s$2" id
  id=$(awk -v n="$name" '$1 == n { print $2 }' "$out/jobs.txt" | tail -n 1)
  if [ -z "$id" ]; then
    id=$("$scoe" submit --server "$addr" --preset "$preset" --mode "$1" --seed "$2" \
      --name "$name" | tail -n 1)
    echo "$name $id $(date -u +%FT%TZ)" >>"$out/jobs.txt"
  fi
  echo "$id"
}

for seed in "$@"; do
  declare -A job=()
  for mode in scoe random; do
    [ -s "$out/mode=$mode,seed=$seed/summary.txt" ] && continue
    job[$mode]=$(job_for "$mode" "$seed")
    echo "seed $seed $mode: job ${job[$mode]}"
  done
  watches=()
  for mode in "${!job[@]}"; do
    "$scoe" watch "${job[$mode]}" --server "$addr" >"$out/logs/watch-$mode-s$seed.out" &
    watches+=($!)
  done
  for w in "${watches[@]}"; do wait "$w" || true; done
  for mode in "${!job[@]}"; do
    "$scoe" results "${job[$mode]}" --server "$addr" --out "$out/mode=$mode,seed=$seed" >/dev/null
    echo "seed $seed $mode: $(tr '\n' ' ' <"$out/mode=$mode,seed=$seed/summary.txt")"
  done
  unset job
done
echo "all pairs done; the server keeps running on $addr (data in $data)"
