// See numerics.h.
#include "common/nn/numerics.h"

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

#include "absl/base/internal/raw_logging.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/base/fnv1a.h"
#include "common/base/rng.h"
#include "common/nn/network.h"

namespace scoe::nn {
namespace {

constexpr int kUnset = -1;
std::atomic<int> active_path{kUnset};

KernelPath BestPath() {
  if (KernelPathSupported(KernelPath::kAvx512)) return KernelPath::kAvx512;
  if (KernelPathSupported(KernelPath::kAvx2)) return KernelPath::kAvx2;
  return KernelPath::kGeneric;
}

KernelPath InitialPath() {
  const char* env = std::getenv("SCOE_NN_KERNELS");
  if (env == nullptr || *env == '\0') return BestPath();
  for (KernelPath p :
       {KernelPath::kGeneric, KernelPath::kAvx2, KernelPath::kAvx512}) {
    if (std::strcmp(env, KernelPathName(p)) == 0) {
      if (KernelPathSupported(p)) return p;
      ABSL_RAW_LOG(WARNING,
                   "SCOE_NN_KERNELS=%s: not supported by this CPU; using %s",
                   env, KernelPathName(BestPath()));
      return BestPath();
    }
  }
  ABSL_RAW_LOG(WARNING,
               "SCOE_NN_KERNELS=%s: expected generic, avx2 or avx512; using %s",
               env, KernelPathName(BestPath()));
  return BestPath();
}

std::string ComputeFingerprint() {
  // Small, but with every layer kind, a ragged tile in every GEMM dimension
  // and more than one k-block in none (the order does not depend on it).
  NetworkConfig config;
  config.in_channels = 3;
  config.height = 6;
  config.width = 7;
  config.conv_layers = 2;
  config.filters = 20;
  config.dense_units = 37;
  config.outputs = 5;
  Network net(config);
  Rng rng(20261214);
  net.InitParams(rng);
  AdamConfig adam_config;
  Adam adam(net.num_params(), adam_config);
  Fnv1a64Hasher hash;
  for (int batch : {1, 3}) {
    std::vector<float> in(static_cast<size_t>(batch) * net.input_size());
    for (float& x : in) x = 2.0f * rng.UniformFloat() - 1.0f;
    std::vector<float> q(static_cast<size_t>(batch) * config.outputs);
    net.Forward(in, batch, absl::MakeSpan(q));
    std::vector<float> dq(q.size());
    for (float& x : dq) x = 2.0f * rng.UniformFloat() - 1.0f;
    std::vector<float> din(in.size());
    net.Backward(dq, batch, absl::MakeSpan(din));
    adam.Step(net.params(), net.grads());
    hash.Update(q.data(), q.size() * sizeof(float));
    hash.Update(din.data(), din.size() * sizeof(float));
    hash.Update(net.params().data(), net.params().size() * sizeof(float));
  }
  const uint64_t h = hash.digest();
  return absl::StrCat(
      kNumericsVersion, "/",
      absl::StrFormat("%08x", static_cast<uint32_t>(h ^ (h >> 32))));
}

}  // namespace

const char* KernelPathName(KernelPath path) {
  switch (path) {
    case KernelPath::kGeneric:
      return "generic";
    case KernelPath::kAvx2:
      return "avx2";
    case KernelPath::kAvx512:
      return "avx512";
  }
  return "unknown";
}

bool KernelPathSupported(KernelPath path) {
  switch (path) {
    case KernelPath::kGeneric:
      return true;
    case KernelPath::kAvx2:
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case KernelPath::kAvx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("fma");
  }
  return false;
}

KernelPath ActiveKernelPath() {
  int p = active_path.load(std::memory_order_relaxed);
  if (p == kUnset) {
    int expected = kUnset;
    active_path.compare_exchange_strong(expected,
                                        static_cast<int>(InitialPath()));
    p = active_path.load(std::memory_order_relaxed);
  }
  return static_cast<KernelPath>(p);
}

absl::Status SetKernelPath(KernelPath path) {
  if (!KernelPathSupported(path)) {
    return absl::FailedPreconditionError(absl::StrCat(
        "kernel path ", KernelPathName(path), " is not supported by this CPU"));
  }
  active_path.store(static_cast<int>(path), std::memory_order_relaxed);
  return absl::OkStatus();
}

std::string NumericsFingerprint() {
  // One per path, since tests switch paths: a single cached value would hide
  // a path whose bits differ.
  static std::once_flag once[3];
  static std::string cache[3];
  const int p = static_cast<int>(ActiveKernelPath());
  std::call_once(once[p], [p] { cache[p] = ComputeFingerprint(); });
  return cache[p];
}

std::string NumericsDescription() {
  std::vector<std::string> supported;
  for (KernelPath p :
       {KernelPath::kGeneric, KernelPath::kAvx2, KernelPath::kAvx512}) {
    if (KernelPathSupported(p)) supported.push_back(KernelPathName(p));
  }
  return absl::StrCat("numerics ", NumericsFingerprint(), " (kernel path ",
                      KernelPathName(ActiveKernelPath()),
                      "; this CPU supports ", absl::StrJoin(supported, ", "),
                      ")");
}

}  // namespace scoe::nn
