// The levels a curriculum works on, behind one small interface: draw one,
// edit one, cross two, measure how far apart two are, name one by a stable
// id, and enumerate them all when the space is finite. A level is a 64-bit
// key (the factory's obstacle mask, canonical); every draw comes from the
// caller's Rng, so a curriculum's choices are a function of its streams.
// The smart factory is the first implementation (common/evolution/
// factory_levels.h); docs/domain.md says what of a job is still
// factory-specific beside this seam.
//
// Thread contract: implementations are immutable after construction; const
// methods may be called from any number of threads at once.
#ifndef SCOE_COMMON_EVOLUTION_LEVELS_H_
#define SCOE_COMMON_EVOLUTION_LEVELS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/base/rng.h"

namespace scoe {

class Levels {
 public:
  virtual ~Levels() = default;

  // A level drawn uniformly from the valid ones.
  virtual uint64_t Sample(Rng& rng) const = 0;
  // `edits` random single edits applied in turn, each kept only if the
  // level stays valid: the level after them (possibly `level` itself).
  virtual uint64_t Mutate(uint64_t level, int edits, Rng& rng) const = 0;
  // A child mixing `a` and `b`, or nullopt when the mix is not a valid level
  // (the draws are spent either way).
  virtual std::optional<uint64_t> Crossover(uint64_t a, uint64_t b,
                                            Rng& rng) const = 0;
  // A metric on levels: 0 for equal levels.
  virtual int Distance(uint64_t a, uint64_t b) const = 0;
  virtual bool IsValid(uint64_t level) const = 0;
  // The level in the domain's text form (errors and logs).
  virtual std::string Format(uint64_t level) const = 0;

  // Whether Count, Enumerate and Id answer: the space is finite and small
  // enough to hold whole.
  virtual bool enumerable() const = 0;
  // How many valid levels there are, and all of them, in id order.
  virtual absl::StatusOr<int64_t> Count() const = 0;
  virtual absl::StatusOr<std::vector<uint64_t>> Enumerate() const = 0;
  // The level's stable id, its position in Enumerate()'s order.
  virtual absl::StatusOr<int64_t> Id(uint64_t level) const = 0;
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_LEVELS_H_
