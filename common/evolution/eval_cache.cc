#include "common/evolution/eval_cache.h"

#include "absl/strings/str_cat.h"

namespace scoe {

void EvalCache::UseVersion(int64_t version) {
  if (version_ == version) return;
  outcomes_.clear();
  order_.clear();
  version_ = version;
}

void EvalCache::Put(uint64_t level, const EpisodeSummary& outcome) {
  if (outcomes_.insert_or_assign(level, outcome).second) {
    order_.push_back(level);
  }
}

void EvalCache::UseTermsVersion(int64_t version) {
  if (terms_version_ == version) return;
  terms_.clear();
  terms_version_ = version;
}

void EvalCache::MarkEntry() {
  entry_version_ = version_;
  entry_count_ = order_.size();
}

void EvalCache::Save(JobCheckpoint* out) const {
  if (version_ != entry_version_ || entry_count_ == 0) return;
  out->set_cache_version(version_);
  for (size_t i = 0; i < entry_count_; ++i) {
    CachedOutcome* c = out->add_cache();
    c->set_scenario(order_[i]);
    *c->mutable_outcome() = outcomes_.at(order_[i]);
  }
}

absl::Status EvalCache::Restore(const JobCheckpoint& cp) {
  if (!cp.has_cache_version()) return absl::OkStatus();
  version_ = cp.cache_version();
  for (const CachedOutcome& o : cp.cache()) {
    if (!outcomes_.emplace(o.scenario(), o.outcome()).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("checkpoint.cache: scenario ", o.scenario(),
                       " appears twice (each scenario is cached once)"));
    }
    order_.push_back(o.scenario());
  }
  return absl::OkStatus();
}

}  // namespace scoe
