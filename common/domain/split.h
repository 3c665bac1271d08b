// The sealed split of a layout's space (issue 33): every scenario belongs to
// one of two halves, by a fixed hash of its 64-bit key (the canonical
// obstacle mask). A job with eval.sealed_split trains, scores and keeps
// levels only from the training half (ScenarioSpace admits nothing else);
// the sealed half is only played to report (certification, the test set).
//
// The hash is SplitMix64's finaliser of the mask, written out here rather
// than absl::Hash, whose values may change between builds and releases: the
// split must be the same on every machine and in every version, so that a
// sealed scenario stays sealed. It needs no enumeration of the space, so it
// holds for any layout, and a scenario's half does not depend on the order
// of any index.
#ifndef SCOE_COMMON_DOMAIN_SPLIT_H_
#define SCOE_COMMON_DOMAIN_SPLIT_H_

#include <cstdint>

#include "absl/strings/string_view.h"

namespace scoe {

enum class Half { kTraining = 0, kSealed = 1 };

// SplitMix64's output function of `mask` (Steele, Lea and Flood 2014).
inline uint64_t SplitHash(uint64_t mask) {
  uint64_t z = mask + 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

inline Half HalfOf(uint64_t mask) {
  return (SplitHash(mask) & 1) == 0 ? Half::kTraining : Half::kSealed;
}

// "training" or "sealed".
inline absl::string_view HalfName(Half h) {
  return h == Half::kTraining ? "training" : "sealed";
}

}  // namespace scoe

#endif  // SCOE_COMMON_DOMAIN_SPLIT_H_
