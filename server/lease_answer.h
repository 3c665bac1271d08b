// A LeaseUnit answer whose training unit borrows the job's learner state
// (~3.5 MB, shared and immutable) instead of holding a copy: the response is
// serialised straight from the job's bytes. The borrowed state is given back
// before the response is destroyed, so the response never frees it.
//
// Threading: one LeaseAnswer is used by one thread at a time; the borrowed
// states are only read (protobuf's const serialisation is safe to run on
// one message from several threads at once).
#ifndef SCOE_SERVER_LEASE_ANSWER_H_
#define SCOE_SERVER_LEASE_ANSWER_H_

#include <memory>
#include <utility>
#include <vector>

#include "proto/scoe_service.pb.h"

namespace scoe {

class LeaseAnswer {
 public:
  LeaseAnswer() = default;
  ~LeaseAnswer() { GiveBack(); }
  LeaseAnswer(const LeaseAnswer&) = delete;
  LeaseAnswer& operator=(const LeaseAnswer&) = delete;

  v1::LeaseUnitResponse& response() { return response_; }
  const v1::LeaseUnitResponse& response() const { return response_; }

  // Puts `learner` into `train` (a unit of response()) without copying it;
  // `train` must not be changed before this answer is destroyed or Clear()ed.
  void Lend(TrainUnit* train, std::shared_ptr<const LearnerState> learner) {
    // The message is only read while it is lent: const_cast for protobuf's
    // ownership-transfer API, which takes a mutable pointer.
    train->unsafe_arena_set_allocated_learner(
        const_cast<LearnerState*>(learner.get()));
    lent_.emplace_back(train, std::move(learner));
  }
  // Whether any learner state is lent.
  bool lends() const { return !lent_.empty(); }

  // A response that owns all of its bytes (the lent states copied): for a
  // caller that keeps it beyond this answer.
  v1::LeaseUnitResponse Copy() const { return response_; }

  // Gives the lent states back and empties the response.
  void Clear() {
    GiveBack();
    response_.Clear();
  }

 private:
  void GiveBack() {
    for (auto& [train, learner] : lent_) train->unsafe_arena_release_learner();
    lent_.clear();
  }

  v1::LeaseUnitResponse response_;
  std::vector<std::pair<TrainUnit*, std::shared_ptr<const LearnerState>>> lent_;
};

}  // namespace scoe

#endif  // SCOE_SERVER_LEASE_ANSWER_H_
