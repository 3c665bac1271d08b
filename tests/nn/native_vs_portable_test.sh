#!/usr/bin/env bash
# The same job gives the same bytes on every build: configures and builds a
# portable (x86-64-v3, AVX2) `scoe` beside this native build, runs
# `scoe run --preset quick` with both, and compares model.pb, learner.pb,
# train.csv, hardest.csv and curve.csv (without its wall-clock column) byte
# for byte. The portable build is configured as deploy/Dockerfile builds the
# image (portable and a unity build), so the native one-file-at-a-time build
# that the tests run on and the image's program are checked against each
# other; it is incremental after the first run and builds only `scoe`.
#
# Usage: native_vs_portable_test.sh SOURCE_DIR NATIVE_BUILD_DIR PORTABLE_BUILD_DIR
set -euo pipefail
src=$1
native_bin=$2/client/scoe
portable_dir=$3
jobs=${SCOE_PORTABLE_JOBS:-2}

cmake -S "$src" -B "$portable_dir" -DCMAKE_BUILD_TYPE=Release \
  -DSCOE_ARCH=portable -DSCOE_BUILD_TESTS=OFF -DSCOE_BUILD_BENCHMARKS=OFF \
  -DSCOE_BUILD_PYTHON_CLIENT=OFF -DCMAKE_UNITY_BUILD=ON \
  >"$portable_dir.configure.log" 2>&1 || { cat "$portable_dir.configure.log"; exit 1; }
cmake --build "$portable_dir" --target scoe -j"$jobs" >"$portable_dir.build.log" 2>&1 ||
  { tail -50 "$portable_dir.build.log"; exit 1; }
portable_bin=$portable_dir/client/scoe

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
run() {  # run NAME BINARY
  "$2" run --preset quick --mode scoe --seed 1 --threads 1 --out "$out/$1" \
    >"$out/$1.log" 2>&1
}
# Side by side, one thread each: the result does not depend on --threads.
start=$SECONDS
run native "$native_bin" & native_pid=$!
run portable "$portable_bin" & portable_pid=$!
wait $native_pid || { cat "$out/native.log"; exit 1; }
wait $portable_pid || { cat "$out/portable.log"; exit 1; }
echo "both runs: $((SECONDS - start)) s"

status=0
for f in model.pb learner.pb train.csv hardest.csv; do
  if cmp -s "$out/native/$f" "$out/portable/$f"; then
    echo "same bytes: $f ($(stat -c %s "$out/native/$f") bytes)"
  else
    echo "DIFFERENT: $f"
    status=1
  fi
done
# curve.csv column 2 is train_seconds, wall-clock time.
cut -d, -f2 --complement "$out/native/curve.csv" >"$out/native.curve"
cut -d, -f2 --complement "$out/portable/curve.csv" >"$out/portable.curve"
if cmp -s "$out/native.curve" "$out/portable.curve"; then
  echo "same bytes: curve.csv without train_seconds:"
  cat "$out/native.curve"
else
  echo "DIFFERENT: curve.csv"
  diff "$out/native.curve" "$out/portable.curve" || true
  status=1
fi
exit $status
