#include "common/replay_buffer.h"

#include <cstring>

#include "absl/strings/str_cat.h"

namespace scoe {

ReplayBuffer::ReplayBuffer(int capacity) : capacity_(capacity) {
  data_.reserve(capacity);
}

void ReplayBuffer::Add(const Transition& t) {
  if (static_cast<int>(data_.size()) < capacity_) {
    data_.push_back(t);
  } else {
    data_[next_] = t;
  }
  next_ = (next_ + 1) % capacity_;
}

void ReplayBuffer::Save(scoe::ReplayData* out) const {
  out->set_capacity(capacity_);
  out->set_size(size());
  out->set_next(next_);
  out->set_record_bytes(sizeof(Transition));
  out->mutable_records()->assign(reinterpret_cast<const char*>(data_.data()),
                                 data_.size() * sizeof(Transition));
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
  data_.resize(in.size());
  std::memcpy(data_.data(), in.records().data(), in.records().size());
  next_ = in.next();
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
