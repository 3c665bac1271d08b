// The hash the golden tests pin results with: 64-bit FNV-1a of the bytes,
// from the offset basis 1469598103934665603 (FNV's is 14695981039346656037,
// one digit longer). Every pinned value was made with that basis, so it
// stays; anything new should use Fnv1a64 (common/base/fnv1a.h).
#ifndef SCOE_TESTS_TESTING_GOLDEN_HASH_H_
#define SCOE_TESTS_TESTING_GOLDEN_HASH_H_

#include <cstdint>
#include <string>

#include "common/base/fnv1a.h"

namespace scoe {

inline uint64_t GoldenHash(const std::string& bytes) {
  return Fnv1a64Hasher(1469598103934665603ull).Update(bytes).digest();
}

}  // namespace scoe

#endif  // SCOE_TESTS_TESTING_GOLDEN_HASH_H_
