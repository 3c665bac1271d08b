// The core's peak single-precision FMA rate, for reporting GEMM GFLOP/s as a
// fraction of what the hardware can do. Each function runs `iterations`
// rounds of independent FMA chains (enough of them to cover the FMA latency
// on every current x86 core) and returns a value to keep the work alive.
#ifndef SCOE_BENCH_NN_PEAK_FMA_H_
#define SCOE_BENCH_NN_PEAK_FMA_H_

namespace scoe::nn {

// Floating-point operations (2 per lane per FMA) in one iteration.
constexpr double kPeakFmaFlopsAvx512 = 24.0 * 16 * 2;
constexpr double kPeakFmaFlopsAvx2 = 12.0 * 8 * 2;

// Only call when the CPU has AVX-512F (resp. AVX2 and FMA).
float PeakFmaAvx512(long iterations);
float PeakFmaAvx2(long iterations);

}  // namespace scoe::nn

#endif  // SCOE_BENCH_NN_PEAK_FMA_H_
