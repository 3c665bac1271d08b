#!/bin/bash
# Compares the C++ Q-network (bench/nn/nn_bench) with the same network and
# training step in PyTorch (torch_dqn.py), all in one run on this machine,
# and prints a table of medians with ratios. See README.md.
#
# Usage: bench/peer/run.sh [BUILD_DIR]   (default: build/ under the repo root)
# Env:   REPS (repetitions per benchmark, default 5),
#        MIN_TIME (seconds per repetition, default 0.5).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "${here}/../.." && pwd)"
build="${1:-${root}/build}"
reps="${REPS:-5}"
min_time="${MIN_TIME:-0.5}"
bench="${build}/bench/nn/nn_bench"
[[ -x "${bench}" ]] || bench="${build}/bench_nn/nn_bench"  # scratch builds
# Debian's interpreter: the first python3 on PATH may lack torch. The C++
# side runs on the kernel path the CPU supports best (SCOE_NN_KERNELS
# overrides it; BM_ForwardPath measures every path).
py=/usr/bin/python3

if [[ ! -x "${bench}" ]]; then
  echo "no ${bench}; build first: cmake -S . -B build && cmake --build build --target nn_bench" >&2
  exit 1
fi
if ! "${py}" -c 'import torch' 2>/dev/null; then
  echo "installing python3-torch with apt-get" >&2
  apt-get update
  DEBIAN_FRONTEND=noninteractive apt-get install -y python3-torch
fi
# python3-torch alone pulls in the netlib reference BLAS, which would make the
# peer's BLAS-backed ops (linear layers, some conv paths) needlessly slow.
if [[ ! -e /usr/lib/x86_64-linux-gnu/openblas-pthread/libblas.so.3 ]]; then
  echo "installing libopenblas0-pthread with apt-get" >&2
  DEBIAN_FRONTEND=noninteractive apt-get install -y libopenblas0-pthread
fi
blas="$(readlink -f /usr/lib/x86_64-linux-gnu/libblas.so.3)"

out="$(mktemp -d)"
trap 'rm -rf "${out}"' EXIT

echo "== ours: ${bench} (${reps} repetitions, medians)" >&2
"${bench}" --benchmark_format=json --benchmark_repetitions="${reps}" \
  --benchmark_report_aggregates_only=true \
  --benchmark_min_time="${min_time}" >"${out}/ours.json"

echo "== torch (a): as installed" >&2
"${py}" "${here}/torch_dqn.py" --reps "${reps}" --min-time "${min_time}" \
  >"${out}/torch_default.json"

# (b) tuned: one thread everywhere, glibc malloc keeping freed memory (no
# trimming, no mmap for blocks under 32 MiB, the largest allowed threshold)
# so repeated tensor allocations do not fault fresh pages in, and
# torch.jit.optimize_for_inference for the forward passes.
echo "== torch (b): tuned" >&2
env OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 \
  GLIBC_TUNABLES=glibc.malloc.trim_threshold=4294967296:glibc.malloc.mmap_threshold=33554432:glibc.malloc.top_pad=67108864 \
  "${py}" "${here}/torch_dqn.py" --threads 1 --jit --reps "${reps}" \
  --min-time "${min_time}" >"${out}/torch_tuned.json"

"${py}" - "${out}" "${blas}" "${OPENBLAS_CORETYPE:-unset}" <<'PYEOF'
import json
import sys

out = sys.argv[1]
ours_raw = json.load(open(out + "/ours.json"))
default = json.load(open(out + "/torch_default.json"))
tuned = json.load(open(out + "/torch_tuned.json"))

ours, gflops = {}, {}
for b in ours_raw["benchmarks"]:
    if b.get("aggregate_name") != "median":
        continue
    name = b["run_name"]
    ours[name] = b.get("items_per_second", 0.0)
    gflops[name] = b.get("GFLOPS", 0.0)

# Targets hold for the 'valid' network of SPEC 3 against tuned PyTorch.
targets = {
    "BM_Forward/same:0/batch:1": 4.0,
    "BM_Forward/same:0/batch:500": 1.2,
    "BM_TrainStep/same:0/batch:32": 2.5,
}
names = [n for n in tuned if not n.startswith("_")]
print()
print("threads: ours 1; torch (a) %d (as installed, jit off); torch (b) %d "
      "(jit %s); torch %s" % (default["_threads"], tuned["_threads"],
                              tuned["_jit"], tuned["_torch"]))
print("torch BLAS: %s (OPENBLAS_CORETYPE=%s)" % (sys.argv[2], sys.argv[3]))
print("units: samples/s for BM_Forward, training steps/s for BM_TrainStep, "
      "per CPU second, medians")
print()
header = "%-30s %12s %12s %12s %9s %9s %7s %5s" % (
    "benchmark", "ours", "torch(a)", "torch(b)", "ours/(a)", "ours/(b)",
    "target", "met")
print(header)
print("-" * len(header))
for n in names:
    o, a, t = ours.get(n, 0.0), default.get(n, 0.0), tuned[n]
    target = targets.get(n)
    met = "" if target is None else ("yes" if o / t >= target else "NO")
    print("%-30s %12.1f %12.1f %12.1f %8.2fx %8.2fx %7s %5s" % (
        n, o, a, t, o / a if a else 0.0, o / t,
        "" if target is None else ">=%.1fx" % target, met))
print()
peak = gflops.get("BM_PeakFma/bits:512", 0.0) or gflops.get(
    "BM_PeakFma/bits:256", 0.0)
def pct(g):
    return "%5.1f%% of peak" % (100.0 * g / peak) if peak else ""
for n in sorted(gflops):
    if n.startswith("BM_PeakFma"):
        print("peak FMA %-36s %7.1f GFLOP/s" % (n[len("BM_PeakFma/"):],
                                               gflops[n]))
for prefix, label in (("BM_Gemm/", "our GEMM"), ("BM_EigenGemm/", "Eigen GEMM")):
    for n in sorted(gflops):
        if n.startswith(prefix):
            print("%-10s %-34s %7.1f GFLOP/s %s" % (
                label, n[len(prefix):], gflops[n], pct(gflops[n])))
for n in ("BM_Forward/same:0/batch:500", "BM_TrainStep/same:0/batch:32"):
    print("%-45s %7.1f GFLOP/s %s" % (n, gflops.get(n, 0.0),
                                      pct(gflops.get(n, 0.0))))
paths = {"0": "generic", "1": "avx2", "2": "avx512"}
for n in sorted(ours):
    if n.startswith("BM_ForwardPath/path:"):
        p = n.split("/")[1].split(":")[1]
        print("forward batch 500 on the %-7s kernel path %9.1f samples/s "
              "(%.1f GFLOP/s)" % (paths.get(p, p), ours[n], gflops.get(n, 0.0)))
PYEOF
