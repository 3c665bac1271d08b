#!/usr/bin/env bash
# The `fuzz` ctest label's driver.
#   run_fuzz.sh build SRC_DIR FUZZ_BUILD_DIR
#     configures SRC_DIR with clang and -DSCOE_FUZZ=ON into FUZZ_BUILD_DIR and
#     builds every fuzz target (ASan + UBSan).
#   run_fuzz.sh run SRC_DIR FUZZ_BUILD_DIR TARGET SECONDS
#     runs fuzz_TARGET for SECONDS on a scratch copy of the seed corpus
#     tests/fuzz/corpus/TARGET (new inputs go to the scratch copy, not the
#     repo). A crash, a sanitizer report, a broken invariant, a timeout or an
#     out-of-memory fails the test; the input is left beside the log as
#     FUZZ_BUILD_DIR/artifacts/TARGET/crash-* (add it to the corpus with the
#     fix). The last line names how many inputs ran.
set -euo pipefail
mode=$1 src=$2 build=$3
case "$mode" in
  build)
    cxx=${SCOE_FUZZ_CXX:-clang++}
    command -v "$cxx" >/dev/null || {
      echo "fuzz: $cxx not found (scripts/install-deps.sh installs clang and libfuzzer-14-dev)" >&2
      exit 1
    }
    cmake -S "$src" -B "$build" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=Release \
      -DSCOE_FUZZ=ON >"$build.configure.log" 2>&1 || { cat "$build.configure.log" >&2; exit 1; }
    cmake --build "$build" --target scoe_fuzz_all -j"${SCOE_FUZZ_JOBS:-$(nproc)}"
    ;;
  run)
    target=$4 seconds=$5
    bin="$build/tests/fuzz/fuzz_$target"
    seeds="$src/tests/fuzz/corpus/$target"
    [ -x "$bin" ] || { echo "fuzz: $bin was not built" >&2; exit 1; }
    [ -d "$seeds" ] || { echo "fuzz: no seed corpus $seeds" >&2; exit 1; }
    work="$build/work/$target"
    artifacts="$build/artifacts/$target"
    rm -rf "$work"
    mkdir -p "$work" "$artifacts"
    # Per-target limits: readers of binary files must not allocate without
    # bound (a small corrupt file asking for a huge network or buffer).
    malloc_limit=2048
    case "$target" in model|learner_state|onnx) malloc_limit=512 ;; esac
    export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:allocator_may_return_null=0}
    export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
    log="$build/fuzz_$target.log"
    status=0
    "$bin" "$work" "$seeds" -max_total_time="$seconds" -timeout=20 \
      -rss_limit_mb=2560 -malloc_limit_mb="$malloc_limit" -max_len=4096 \
      -print_final_stats=1 -artifact_prefix="$artifacts/" >"$log" 2>&1 || status=$?
    tail -n 25 "$log"
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    echo "fuzz_$target: ${runs:-?} inputs in ${seconds}s, exit $status (log: $log)"
    exit "$status"
    ;;
  *)
    echo "usage: run_fuzz.sh build SRC BUILD | run SRC BUILD TARGET SECONDS" >&2
    exit 2
    ;;
esac
