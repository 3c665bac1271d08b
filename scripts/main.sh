#!/usr/bin/env bash
# The main job, distributed: installs what is missing (only what the three
# binaries need), builds only them (into build/main), starts a
# scoe-server (temporary data directory), one learner and two evaluators on
# loopback, submits the `quick` SCoE job and its random baseline (same seed)
# side by side, watches them, fetches their results and prints the comparison
# table; the Lab (the web view, docs/distributed.md) serves the jobs live at
# the address it prints (SCOE_LAB_LISTEN, default 127.0.0.1:0: a free port).
# Everything it started is stopped on exit. Results (and the process
# logs) go to ${SCOE_OUT:-out/quick-distributed}; seed ${SCOE_SEED:-1}.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh --binaries
build=${SCOE_BUILD_DIR:-build}/main
out=${SCOE_OUT:-out/quick-distributed}
seed=${SCOE_SEED:-1}
scoe="$build/client/scoe"
work=$(mktemp -d /tmp/scoe-main-XXXXXX)
mkdir -p "$out/logs"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  cp "$work"/*.log "$out/logs/" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT INT TERM

"$build/server/scoe-server" --listen 127.0.0.1:0 --port-file "$work/port" \
  --data-dir "$work/data" --metrics-listen 127.0.0.1:0 \
  --http-listen "${SCOE_LAB_LISTEN:-127.0.0.1:0}" --http-port-file "$work/lab-port" \
  2>"$work/server.log" &
pids+=($!)
for _ in $(seq 100); do [ -s "$work/port" ] && break; sleep 0.1; done
[ -s "$work/port" ] || { echo "scoe-server did not start; see $work/server.log" >&2; exit 2; }
addr="127.0.0.1:$(cat "$work/port")"
echo "scoe-server on $addr (data in $work/data)"
for _ in $(seq 50); do [ -s "$work/lab-port" ] && break; sleep 0.1; done
echo "the Lab (live web view of the jobs): http://127.0.0.1:$(cat "$work/lab-port")/"

"$build/worker/scoe-worker" --server "$addr" --role learner 2>"$work/learner.log" &
pids+=($!)
for i in 1 2; do
  "$build/worker/scoe-worker" --server "$addr" --role evaluator 2>"$work/evaluator-$i.log" &
  pids+=($!)
done

declare -A job
for mode in scoe random; do
  job[$mode]=$("$scoe" submit --server "$addr" --preset quick --mode "$mode" --seed "$seed" \
    --name "quick-$mode" | tail -n 1)
  echo "submitted $mode job ${job[$mode]}"
done
# Both watches run at once; each line names its job.
"$scoe" watch "${job[random]}" --server "$addr" >"$work/watch-random.out" &
watch_random=$!
"$scoe" watch "${job[scoe]}" --server "$addr" >"$work/watch-scoe.out"
wait "$watch_random"

printf '\n%-7s %-6s %-18s %-16s %-16s %-12s %s\n' mode job "final test score" \
  "success rate %" "optimality gap" "wall time s" "results"
for mode in scoe random; do
  dir="$out/$mode"
  "$scoe" results "${job[$mode]}" --server "$addr" --out "$dir" >/dev/null
  wall=$(sed -n 's/.*(wall \([0-9.]*\)s).*/\1/p' "$work/watch-$mode.out")
  awk -v mode="$mode" -v j="${job[$mode]}" -v wall="$wall" -v dir="$dir" '
    { v[$1] = $2 }
    END { printf "%-7s %-6s %-18.1f %-16.1f %-16.1f %-12s %s\n", mode, j,
          v["final_mean_score"], 100 * v["final_success_rate"], v["final_mean_gap"], wall, dir }
  ' "$dir/summary.txt"
done
echo "(seed $seed, preset quick; 1 learner + 2 evaluators on loopback; logs in $out/logs)"
