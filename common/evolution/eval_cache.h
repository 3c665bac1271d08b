// The evaluation part of a job's state: the greedy outcomes of the current
// model version (the fitness cache of SPEC section 5), in the order they
// arrived, and the score terms beside them for the curricula that ask for
// more than the outcome. Both are dropped when the model changes. The
// outcomes as they stood when the current phase started are part of the
// checkpoint (a restored job does not evaluate them again, so its work
// counters equal an uninterrupted run's); the terms are not (a restored
// scoring phase asks for them again).
//
// Not thread-safe; the Coordinator that owns it serialises calls.
#ifndef SCOE_COMMON_EVOLUTION_EVAL_CACHE_H_
#define SCOE_COMMON_EVOLUTION_EVAL_CACHE_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "common/evolution/scores.h"
#include "proto/job.pb.h"

namespace scoe {

class EvalCache {
 public:
  // Clears the outcomes if they are of another version than `version`.
  void UseVersion(int64_t version);
  bool Contains(uint64_t level) const { return outcomes_.contains(level); }
  const EpisodeSummary& Outcome(uint64_t level) const {
    return outcomes_.at(level);
  }
  void Put(uint64_t level, const EpisodeSummary& outcome);

  // The same for score terms.
  void UseTermsVersion(int64_t version);
  bool HasTerms(uint64_t level) const { return terms_.contains(level); }
  const ScoreInputs& Terms(uint64_t level) const { return terms_.at(level); }
  ScoreInputs& MutableTerms(uint64_t level) { return terms_[level]; }

  // Remembers how far the outcomes went when a phase started: what Save
  // writes.
  void MarkEntry();
  void Save(JobCheckpoint* out) const;
  // InvalidArgument for a scenario cached twice.
  absl::Status Restore(const JobCheckpoint& cp);

 private:
  absl::flat_hash_map<uint64_t, EpisodeSummary> outcomes_;
  std::vector<uint64_t> order_;  // outcomes_' keys, as they came
  int64_t version_ = -1;
  int64_t entry_version_ = -1;
  size_t entry_count_ = 0;
  absl::flat_hash_map<uint64_t, ScoreInputs> terms_;
  int64_t terms_version_ = -1;
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_EVAL_CACHE_H_
