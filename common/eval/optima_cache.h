// The optima cache: exact optimal scores, solved once. In memory per job
// (SolvedOptima, for the fitness functions and scores that need optima), and
// on disk per layout, the cache that `scoe certify` keeps (an
// `OptimaCache` file, proto/certify.proto): the optimum of every valid
// scenario in enumeration order, so that certifying a second agent on the same
// layout skips the planner. One file per layout, named by a hash of the
// resolved layout; a file is used only if its layout, its scenario list and
// its own digest all check out.
#ifndef SCOE_COMMON_EVAL_OPTIMA_CACHE_H_
#define SCOE_COMMON_EVAL_OPTIMA_CACHE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "common/domain/layout.h"
#include "common/domain/solver.h"
#include "proto/certify.pb.h"

namespace scoe {

// In memory: the exact optimal score of each scenario asked for, solved once
// and kept for the life of the object (a job: optima do not depend on the
// agent). Not thread-safe.
class SolvedOptima {
 public:
  // `layout` must outlive the cache.
  explicit SolvedOptima(const FactoryLayout& layout);
  SolvedOptima(const SolvedOptima&) = delete;
  SolvedOptima& operator=(const SolvedOptima&) = delete;

  // The solver's error for an invalid or unsolvable scenario.
  absl::StatusOr<int> Get(uint64_t mask);
  size_t size() const { return cache_.size(); }

 private:
  Solver solver_;
  absl::flat_hash_map<uint64_t, int> cache_;
};

inline constexpr int kOptimaCacheFormatVersion = 1;

// $XDG_CACHE_HOME/scoe if that is set (and absolute), else $HOME/.cache/scoe;
// empty when neither variable is set.
std::string DefaultCacheDir();
// `dir`/optima-<16 hex digits>.pb, the digits a hash of the resolved layout
// (max_steps and rewards included).
std::string OptimaCachePath(const std::string& dir,
                            const FactoryLayout& layout);

// FNV-1a (64 bit) of the masks, each as 8 little-endian bytes.
uint64_t MasksDigest(absl::Span<const uint64_t> masks);
// FNV-1a (64 bit) of the optima, each as 4 little-endian bytes.
uint64_t OptimaDigest(absl::Span<const int> optima);

// The optima of a parsed cache for `layout` and `masks` (its enumeration), or
// DataLoss naming (as `name`) what does not check out. The digests catch
// accidental damage, not deliberate edits.
absl::StatusOr<std::vector<int>> OptimaFromCache(
    const OptimaCache& cache, const FactoryLayout& layout,
    absl::Span<const uint64_t> masks, absl::string_view name);
// The optima stored at `path` for `layout` and `masks` (its enumeration).
// NotFound when there is no file; otherwise an error naming what does not
// check out (not an OptimaCache, another format version or layout, another
// scenario list, a digest mismatch): the caller rebuilds it.
absl::StatusOr<std::vector<int>> LoadOptimaCache(
    const std::string& path, const FactoryLayout& layout,
    absl::Span<const uint64_t> masks);
// Writes the cache file (creating `path`'s directory if needed) so that a
// reader never sees a torn file, even with several writers at once.
absl::Status SaveOptimaCache(const std::string& path,
                             const FactoryLayout& layout,
                             absl::Span<const uint64_t> masks,
                             absl::Span<const int> optima);

}  // namespace scoe

#endif  // SCOE_COMMON_EVAL_OPTIMA_CACHE_H_
