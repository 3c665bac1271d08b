# Shared by the deployment tests (sourced): logging, bounded waits and the
# comparison of two results directories.

log() { printf '[%s %s] %s\n' "$(date +%H:%M:%S)" "${TEST_NAME:-test}" "$*" >&2; }
fail() { log "FAIL: $*"; exit 1; }
# Exit code 77 is ctest's SKIP_RETURN_CODE for these tests: never a pass.
skip() { log "SKIPPED: $*"; exit 77; }
# Under `set -e` an unguarded command that fails ends the test with no
# message of its own; name it (errtrace: also inside functions). Guarded
# commands (`cmd || fail ...`, conditions) do not trigger it, nor does
# anything run under `set +e` (the cleanup handlers).
set -o errtrace
trap 'rc=$?; [[ $- != *e* ]] || log "FAIL: line $LINENO: exit $rc from: $BASH_COMMAND"' ERR

# wait_for SECONDS DESCRIPTION CMD...: runs CMD every second until it
# succeeds; fails the test after SECONDS.
wait_for() {
  local limit=$1 what=$2
  shift 2
  local start=$SECONDS
  until "$@" >/dev/null 2>&1; do
    ((SECONDS - start < limit)) || fail "timed out after ${limit}s waiting for $what"
    sleep 1
  done
}

# same_results REF DIR: the distributed run reproduced the in-process one:
# model bytes, hardest scenarios, every training episode, and every test-set
# snapshot (curve.csv without its wall-time column).
same_results() {
  local ref=$1 dir=$2 f
  for f in model.pb hardest.csv train.csv; do
    [ -s "$dir/$f" ] || fail "$dir/$f is missing or empty"
    cmp -s "$ref/$f" "$dir/$f" || fail "$dir/$f differs from $ref/$f"
  done
  cmp -s <(cut -d, -f1,3- "$ref/curve.csv") <(cut -d, -f1,3- "$dir/curve.csv") ||
    fail "$dir/curve.csv differs from $ref/curve.csv (wall-time column aside)"
  log "results in $dir equal $ref ($(wc -l <"$dir/curve.csv") curve rows, model $(stat -c %s "$dir/model.pb") bytes)"
}
