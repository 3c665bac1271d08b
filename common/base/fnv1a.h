// 64-bit FNV-1a (Fowler, Noll, Vo): the one fast, non-cryptographic hash of
// the project. It names random streams (rng.h), digests the numerics
// fingerprint probe (nn/numerics.cc) and the optima cache (optima_cache.cc),
// and, from another offset basis, pins golden results in the tests
// (tests/golden_hash.h). Names that must be checkable with a
// standard tool use SHA-256 instead (content_hash.h).
//
// Header-only on purpose: rng.h is header-only and used by every library, and
// scoe_nn must not depend on the library that holds content_hash.cc (which
// also links libcrypto), so this sits below both.
#ifndef SCOE_COMMON_BASE_FNV1A_H_
#define SCOE_COMMON_BASE_FNV1A_H_

#include <cstddef>
#include <cstdint>

#include "absl/strings/string_view.h"

namespace scoe {

// Streaming form, for callers that feed several pieces: the digest of the
// concatenation of everything fed, in order.
class Fnv1a64Hasher {
 public:
  static constexpr uint64_t kOffsetBasis = 0xcbf29ce484222325ULL;
  static constexpr uint64_t kPrime = 0x100000001b3ULL;

  Fnv1a64Hasher() = default;
  // Starts from `offset_basis` instead of FNV's; only for a digest that was
  // pinned with another basis (tests/golden_hash.h).
  explicit Fnv1a64Hasher(uint64_t offset_basis) : h_(offset_basis) {}

  Fnv1a64Hasher& Update(absl::string_view bytes) {
    for (char c : bytes) Byte(static_cast<unsigned char>(c));
    return *this;
  }
  // `n` bytes at `data` as they lie in memory (host byte order for numbers).
  Fnv1a64Hasher& Update(const void* data, size_t n) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) Byte(p[i]);
    return *this;
  }
  // The low `bytes` bytes (0 to 8) of `value`, least significant first, so
  // the digest is the same on every machine whatever its byte order.
  Fnv1a64Hasher& UpdateLittleEndian(uint64_t value, int bytes) {
    for (int b = 0; b < bytes; ++b) Byte((value >> (8 * b)) & 0xff);
    return *this;
  }

  uint64_t digest() const { return h_; }

 private:
  void Byte(unsigned char c) {
    h_ ^= c;
    h_ *= kPrime;
  }

  uint64_t h_ = kOffsetBasis;
};

// FNV-1a 64 of `bytes`.
inline uint64_t Fnv1a64(absl::string_view bytes) {
  return Fnv1a64Hasher().Update(bytes).digest();
}

}  // namespace scoe

#endif  // SCOE_COMMON_BASE_FNV1A_H_
