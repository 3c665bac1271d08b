#!/usr/bin/env bash
# The distributed job across "hosts" without containers (ctest label
# `multihost`): four network namespaces joined to the server's by veth pairs,
# with addresses that exist only inside them — scoe-server in one, the learner
# in another, two evaluators in two more. A quick job runs across them; one
# evaluator's link is cut mid-run (ip link set ... down) until the server has
# counted its lease as expired, then restored. The job must end with exactly
# the result of `scoe run` on loopback, and its status must count the expired
# lease. Bounded in time; the namespaces go even when the test fails.
# Exit 77 (SKIPPED) without root or iproute2.
#   usage: multihost_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
TEST_NAME=multihost
bin=$(cd "${1:?usage: multihost_test.sh BUILD_DIR SOURCE_DIR}" && pwd)
src=$(cd "${2:?usage: multihost_test.sh BUILD_DIR SOURCE_DIR}" && pwd)
# shellcheck source=tests/deploy/lib.sh
. "$src/tests/deploy/lib.sh"
[ "$(id -u)" -eq 0 ] || skip "needs root for ip netns"
command -v ip >/dev/null || skip "iproute2 (ip) is not installed"

scoe=$bin/client/scoe
# Names unique to this run (interface names stay under 16 bytes).
tag=$(printf '%04x' $(($$ % 65536)))
srv=scoe-srv-$tag
hosts=(lrn ev1 ev2)
work=$(mktemp -d /tmp/scoe-multihost-XXXXXX)
pids=()
cleanup() {
  local code=$?
  set +e
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  wait 2>/dev/null
  for h in "${hosts[@]}"; do ip netns del "scoe-$h-$tag" 2>/dev/null; done
  ip netns del "$srv" 2>/dev/null
  if [ "$code" -ne 0 ]; then
    for f in "$work"/*.log; do log "--- $f"; tail -n 8 "$f" >&2; done
  fi
  rm -rf "$work"
  exit "$code"
}
trap cleanup EXIT INT TERM

ip netns add "$srv" || skip "cannot create network namespaces here"
ip -n "$srv" link set lo up
# Host i (1..3) sits at 10.213.i.2/24 behind veth sv<tag><i> (server side,
# 10.213.i.1/24).
i=0
for h in "${hosts[@]}"; do
  i=$((i + 1))
  ns=scoe-$h-$tag
  ip netns add "$ns"
  ip -n "$ns" link set lo up
  ip link add "sv$tag$i" netns "$srv" type veth peer name "hv$tag$i" netns "$ns"
  ip -n "$srv" addr add "10.213.$i.1/24" dev "sv$tag$i"
  ip -n "$ns" addr add "10.213.$i.2/24" dev "hv$tag$i"
  ip -n "$srv" link set "sv$tag$i" up
  ip -n "$ns" link set "hv$tag$i" up
done
# The server's addresses exist only in its namespace: not on this host.
if ip -o addr show | grep '10\.213\.1\.1/' >/dev/null; then fail "10.213.1.1 leaked into the host namespace"; fi

# Short leases, so a cut link costs seconds, not half a minute.
ip netns exec "$srv" "$bin/server/scoe-server" --listen 0.0.0.0:50051 \
  --data-dir "$work/data" --lease-seconds 3 2>"$work/server.log" &
pids+=($!)
client() { ip netns exec "$srv" "$scoe" "$@" --server 127.0.0.1:50051; }
wait_for 30 "scoe-server in $srv" client list
i=0
for h in "${hosts[@]}"; do
  i=$((i + 1))
  role=evaluator
  [ "$h" = lrn ] && role=learner
  ip netns exec "scoe-$h-$tag" "$bin/worker/scoe-worker" --server "10.213.$i.1:50051" \
    --role "$role" --name "$h" 2>"$work/$h.log" &
  pids+=($!)
done
# A worker cannot reach the server by any other address (no route).
if ip netns exec "scoe-ev1-$tag" "$scoe" list --server 10.213.3.1:50051 >/dev/null 2>&1; then
  fail "ev1 reached the server through ev2's link"
fi

# The quick job in units of two scenarios and with a larger test set, so that
# each test-set snapshot is 2,000 units and lasts seconds with both
# evaluators leasing: a cut during one then catches ev1 holding units.
# (Evaluators lease 16 units per call and a 1,000-scenario snapshot was over
# before a status call could see it under load. Results do not depend on the
# unit size; the reference runs the same spec.)
cat >"$work/spec.textproto" <<'SPEC'
preset: "quick"
eval_unit_size: 2
eval { test_count: 4000 }
SPEC
job=$(client submit --config "$work/spec.textproto" --seed 1 | tail -n 1)
log "submitted $job"
# The reference on loopback while the job runs.
"$scoe" run --config "$work/spec.textproto" --seed 1 --out "$work/ref" >/dev/null 2>"$work/ref.log" &
ref_pid=$!
pids+=("$ref_pid")

status() { client status "$job"; }
expired() { status | sed -n 's/.* \([0-9]*\) leases expired.*/\1/p'; }
# An evaluation phase with units still queued (so evaluators are leasing for
# a while yet), once ev1 has registered.
evaluating() {
  local st queued
  st=$(status) || return 1
  grep -Eq 'phase (snapshot|generation|reevaluate)' <<<"$st" || return 1
  queued=$(sed -n 's/^ *units: \([0-9]*\) queued.*/\1/p' <<<"$st")
  [ "${queued:-0}" -ge 100 ] && grep -q 'ev1' "$work/server.log"
}
# Cut ev1's link, during an evaluation phase with units queued, until the
# server gives one of its leases up. If ev1 held no unit at that moment,
# restore, give it 5 s to reconnect, and cut again (bounded).
cut_ok=""
for attempt in 1 2 3 4 5 6 7 8; do
  # Phases change within a second: poll fast (bounded: the job ends first).
  for _ in $(seq 1500); do
    evaluating && break
    status | grep -q 'succeeded' && break
    sleep 0.1
  done
  before=$(expired)
  ip -n "$srv" link set "sv${tag}2" down
  log "cut ev1's link (attempt $attempt, $before leases expired so far)"
  for _ in $(seq 10); do
    sleep 1
    [ "$(expired)" -gt "$before" ] && { cut_ok=1; break; }
  done
  ip -n "$srv" link set "sv${tag}2" up
  [ -n "$cut_ok" ] && break
  status | grep 'succeeded' >/dev/null && break
  sleep 5
done
[ -n "$cut_ok" ] || fail "no lease expired while ev1's link was down"
log "restored ev1's link; $(expired) leases expired"

timeout 900 ip netns exec "$srv" "$scoe" watch "$job" --server 127.0.0.1:50051 >"$work/watch.log" 2>&1 ||
  { tail -n 3 "$work/watch.log" >&2; fail "job $job did not succeed"; }
client results "$job" --out "$work/$job" >/dev/null
wait "$ref_pid" || fail "the loopback reference run failed"
same_results "$work/ref" "$work/$job"
[ "$(expired)" -ge 1 ] || fail "the job's status does not count the expired lease"
log "PASS: $(status | grep -o '[0-9]* leases expired')"
