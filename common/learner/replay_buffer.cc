#include "common/learner/replay_buffer.h"

#include <algorithm>
#include <cstring>

#include "absl/base/internal/raw_logging.h"
#include "absl/strings/str_cat.h"

namespace scoe {

ReplayBuffer::ReplayBuffer(int capacity, bool prioritized)
    : capacity_(capacity) {
  data_.reserve(capacity);
  if (prioritized) tree_ = std::make_unique<SumTree>(capacity);
}

void ReplayBuffer::Add(const Transition& t) {
  if (static_cast<int>(data_.size()) < capacity_) {
    data_.push_back(t);
  } else {
    data_[next_] = t;
  }
  if (tree_) tree_->Set(next_, max_priority_);
  next_ = (next_ + 1) % capacity_;
}

int ReplayBuffer::SampleProportional(double u) const {
  ABSL_RAW_CHECK(tree_ != nullptr && size() > 0,
                 "SampleProportional: not prioritized or empty");
  return std::min(tree_->Find(u * tree_->Total()), size() - 1);
}

void ReplayBuffer::SetPriority(int i, double priority) {
  ABSL_RAW_CHECK(tree_ != nullptr && i >= 0 && i < size(),
                 "SetPriority: not prioritized or bad slot");
  tree_->Set(i, priority);
  max_priority_ = std::max(max_priority_, priority);
}

void ReplayBuffer::Save(scoe::ReplayData* out) const {
  out->set_capacity(capacity_);
  out->set_size(size());
  out->set_next(next_);
  out->set_record_bytes(sizeof(Transition));
  out->mutable_records()->assign(reinterpret_cast<const char*>(data_.data()),
                                 data_.size() * sizeof(Transition));
  if (tree_) {
    out->mutable_priorities()->Resize(size(), 0.0);
    for (int i = 0; i < size(); ++i) out->set_priorities(i, tree_->Get(i));
    out->set_max_priority(max_priority_);
  }
}

absl::Status ReplayBuffer::Load(const scoe::ReplayData& in) {
  if (in.capacity() != capacity_) {
    return absl::InvalidArgumentError(
        absl::StrCat("replay.capacity: ", in.capacity(),
                     " does not match the config's ", capacity_));
  }
  if (in.record_bytes() != static_cast<int>(sizeof(Transition))) {
    return absl::InvalidArgumentError(
        absl::StrCat("replay.record_bytes: ", in.record_bytes(),
                     " (this build reads ", sizeof(Transition), ")"));
  }
  if (in.size() < 0 || in.size() > capacity_ || in.next() < 0 ||
      in.next() >= capacity_ ||
      (in.size() < capacity_ && in.next() != in.size()) ||
      in.records().size() !=
          static_cast<size_t>(in.size()) * sizeof(Transition)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "replay: size ", in.size(), ", next ", in.next(), " and ",
        in.records().size(), " record bytes are inconsistent with capacity ",
        capacity_));
  }
  if (tree_) {
    if (in.priorities_size() != in.size() || !(in.max_priority() > 0)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "replay.priorities: ", in.priorities_size(), " for ", in.size(),
          " transitions, max_priority ", in.max_priority(),
          " (prioritized replay needs one per transition and a positive "
          "maximum)"));
    }
    for (double p : in.priorities()) {
      if (!(p >= 0)) {
        return absl::InvalidArgumentError(
            absl::StrCat("replay.priorities: negative priority ", p));
      }
    }
  } else if (in.priorities_size() != 0) {
    return absl::InvalidArgumentError(
        "replay.priorities: present, but the config's replay is uniform");
  }
  data_.resize(in.size());
  std::memcpy(data_.data(), in.records().data(), in.records().size());
  next_ = in.next();
  if (tree_) {
    tree_ = std::make_unique<SumTree>(capacity_);
    for (int i = 0; i < in.size(); ++i) tree_->Set(i, in.priorities(i));
    max_priority_ = in.max_priority();
  }
  return absl::OkStatus();
}

absl::Status ReplayBuffer::CheckRecords(const FactoryLayout& layout) const {
  const uint64_t allowed = layout.AllCells() & ~layout.ws_mask;
  for (int i = 0; i < size(); ++i) {
    const Transition& t = data_[i];
    absl::Status s;
    if ((t.obstacles() & ~allowed) != 0 ||
        (t.obstacles() >> layout.start & 1)) {
      s = absl::InvalidArgumentError("obstacles off the free cells");
    } else if (t.action >= kNumActions || t.terminal > 1) {
      s = absl::InvalidArgumentError(
          absl::StrCat("action ", int{t.action}, ", terminal ", int{t.terminal},
                       " out of range"));
    } else if (s = CheckState(layout, t.state); s.ok()) {
      s = CheckState(layout, t.next);
    }
    if (!s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("replay record ", i, ": ", s.message()));
    }
  }
  return absl::OkStatus();
}

}  // namespace scoe
