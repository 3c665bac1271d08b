// Which micro-kernel the network's arithmetic runs on, and the identity of
// that arithmetic. All paths compute the same bits (see docs/learning.md,
// "Kernels"); the path is chosen at run time from the CPU, can be forced
// with the environment variable SCOE_NN_KERNELS=generic|avx2|avx512, and
// tests switch it with SetKernelPath to compare the paths in one binary.
// Thread-safe: the path is one atomic, read once per GEMM.
#ifndef SCOE_COMMON_NN_NUMERICS_H_
#define SCOE_COMMON_NN_NUMERICS_H_

#include <string>

#include "absl/status/status.h"

namespace scoe::nn {

enum class KernelPath { kGeneric, kAvx2, kAvx512 };

// "generic", "avx2", "avx512".
const char* KernelPathName(KernelPath path);
// Whether this CPU (and OS) can run `path`; kGeneric always.
bool KernelPathSupported(KernelPath path);
// The path in use: the best supported one, unless SCOE_NN_KERNELS or
// SetKernelPath chose another.
KernelPath ActiveKernelPath();
// Fails (and changes nothing) when the CPU cannot run `path`.
absl::Status SetKernelPath(KernelPath path);

// Version of the kernels' arithmetic: bumped whenever a change could move a
// single bit of any result.
inline constexpr const char kNumericsVersion[] = "scoe-nn-1";

// The identity of this binary's arithmetic, e.g. "scoe-nn-1/5d2c81f0": the
// version and a digest of the bytes of a small probe (forward, backward and
// an Adam step of a fixed network at batch sizes 1 and 3) run on the active
// path. Equal strings mean equal numerics; every path gives the same string
// today, which the test suite checks. Computed on first call (~1 ms).
std::string NumericsFingerprint();

// One line for `scoe version` and `scoe-worker --version`: the fingerprint,
// the active path and the paths this CPU supports, e.g. "numerics
// scoe-nn-1/5d2c81f0 (kernel path avx512; this CPU supports generic, avx2,
// avx512)".
std::string NumericsDescription();

}  // namespace scoe::nn

#endif  // SCOE_COMMON_NN_NUMERICS_H_
