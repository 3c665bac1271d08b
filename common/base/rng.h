// A small, portable, seedable random generator whose whole state is two
// 64-bit words, so it can be saved in a protobuf message and restored
// bit-exactly on any platform. Every random stream of a job derives from the
// job's seed with `Rng::Derive(seed, "name")`, so any run can be replayed.
//
// std::mt19937_64 would also be portable, but its state is 2.5 KB and the
// standard library's distributions are not the same across implementations;
// the draws below (Lemire's unbiased bounded integers, 24-bit floats) are.
// Not thread-safe: give each thread its own stream.
#ifndef SCOE_COMMON_BASE_RNG_H_
#define SCOE_COMMON_BASE_RNG_H_

#include <cstdint>

#include "absl/strings/string_view.h"
#include "common/base/fnv1a.h"

namespace scoe {

// PCG-XSL-RR 128/64 (O'Neill 2014) on unsigned __int128.
class Rng {
 public:
  explicit Rng(uint64_t seed = 0) { Seed(seed); }

  // A stream for `name` under `seed`: independent of other names.
  static Rng Derive(uint64_t seed, absl::string_view name) {
    const uint64_t h = Fnv1a64(name);
    return Rng(Mix(seed) ^ Mix(h + 0x9e3779b97f4a7c15ULL));
  }
  static Rng Derive(uint64_t seed, absl::string_view name, uint64_t id) {
    Rng r = Derive(seed, name);
    return Rng(r.Next() ^ Mix(id + 0x632be59bd9b4e019ULL));
  }

  void Seed(uint64_t seed) {
    state_ = 0;
    inc_ = (static_cast<unsigned __int128>(Mix(seed ^ 0xda3e39cb94b95bdbULL))
                << 64 |
            Mix(seed)) |
           1;
    Next();
    state_ += static_cast<unsigned __int128>(Mix(seed + 1)) << 64 | seed;
    Next();
  }

  uint64_t Next() {
    state_ = state_ * kMultiplier + inc_;
    const uint64_t hi = static_cast<uint64_t>(state_ >> 64);
    const uint64_t lo = static_cast<uint64_t>(state_);
    const unsigned rot = static_cast<unsigned>(hi >> 58);
    const uint64_t x = hi ^ lo;
    return (x >> rot) | (x << ((64 - rot) & 63));
  }

  // Uniform in [0, n), n > 0, without modulo bias.
  uint64_t Uniform(uint64_t n) {
    unsigned __int128 m = static_cast<unsigned __int128>(Next()) * n;
    uint64_t l = static_cast<uint64_t>(m);
    if (l < n) {
      const uint64_t t = (0 - n) % n;
      while (l < t) {
        m = static_cast<unsigned __int128>(Next()) * n;
        l = static_cast<uint64_t>(m);
      }
    }
    return static_cast<uint64_t>(m >> 64);
  }

  // Uniform in [0, 1) with 24 random bits (exact in float).
  float UniformFloat() { return (Next() >> 40) * (1.0f / 16777216.0f); }
  // Uniform in [0, 1) with 53 random bits.
  double UniformDouble() { return (Next() >> 11) * (1.0 / 9007199254740992.0); }
  bool Bernoulli(double p) { return UniformDouble() < p; }

  // The whole state as four words, for persistence.
  struct State {
    uint64_t state_hi, state_lo, inc_hi, inc_lo;
  };
  State Save() const {
    return {static_cast<uint64_t>(state_ >> 64), static_cast<uint64_t>(state_),
            static_cast<uint64_t>(inc_ >> 64), static_cast<uint64_t>(inc_)};
  }
  void Restore(const State& s) {
    state_ = static_cast<unsigned __int128>(s.state_hi) << 64 | s.state_lo;
    inc_ = (static_cast<unsigned __int128>(s.inc_hi) << 64 | s.inc_lo) | 1;
  }

  bool operator==(const Rng& o) const {
    return state_ == o.state_ && inc_ == o.inc_;
  }

 private:
  static uint64_t Mix(uint64_t z) {  // splitmix64 finaliser
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  static constexpr unsigned __int128 kMultiplier =
      static_cast<unsigned __int128>(2549297995355413924ULL) << 64 |
      4865540595714422341ULL;

  unsigned __int128 state_ = 0;
  unsigned __int128 inc_ = 1;
};

}  // namespace scoe

#endif  // SCOE_COMMON_BASE_RNG_H_
