// The hash the golden tests pin results with: 64-bit FNV-1a of the bytes.
#ifndef SCOE_TESTS_GOLDEN_HASH_H_
#define SCOE_TESTS_GOLDEN_HASH_H_

#include <cstdint>
#include <string>

namespace scoe {

inline uint64_t Fnv1a(const std::string& bytes) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace scoe

#endif  // SCOE_TESTS_GOLDEN_HASH_H_
