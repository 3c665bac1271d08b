// What the hub fuzz target (tests/fuzz/hub_fuzz.cc) and the wire tests
// (tests/server/rpc_input_test.cc) both check about the server's jobs: a
// tiny job that runs in milliseconds, and the invariant that a refused call
// leaves every job's status as it was. gtest-free, so the fuzz target uses it.
#ifndef SCOE_TESTS_TESTING_HUB_CHECKS_H_
#define SCOE_TESTS_TESTING_HUB_CHECKS_H_

#include <string>

#include "google/protobuf/util/message_differencer.h"
#include "proto/job.pb.h"
#include "proto/scoe_service.pb.h"

namespace scoe::testing {

// The `quick` preset cut down to 8 episodes, a population of 4 for one
// generation, 4 test scenarios and a network of a few hundred weights.
inline JobSpec TinyJobSpec() {
  JobSpec s;
  s.set_preset("quick");
  s.set_episodes(8);
  s.set_eval_unit_size(2);
  GaConfig* ga = s.mutable_ga();
  ga->set_mu(4);
  ga->set_lambda(4);
  ga->set_generations(1);
  ga->set_tournament(2);
  EvalProtocol* ev = s.mutable_eval();
  ev->set_test_count(4);
  ev->set_snapshot_every(4);
  ev->set_hardest_count(2);
  DqnConfig* d = s.mutable_dqn();
  d->mutable_network()->set_filters(4);
  d->mutable_network()->set_dense_units(8);
  d->set_replay_capacity(64);
  d->set_warmup(8);
  d->set_batch_size(4);
  d->set_target_sync(10);
  return s;
}

// Every job's status (List) without the wall clock, the one field that moves
// by itself: two of these are equal when no call changed any job.
inline v1::ListResponse StableStatuses(v1::ListResponse all) {
  for (v1::JobStatus& j : *all.mutable_jobs()) j.clear_wall_seconds();
  return all;
}

// StableStatuses without the duplicate counts: what an ignored duplicate
// completion may change.
inline v1::ListResponse WithoutDuplicates(v1::ListResponse all) {
  for (v1::JobStatus& j : *all.mutable_jobs()) j.clear_duplicate_completions();
  return all;
}

// Empty when `a` and `b` are equal, else what differs (for test messages).
inline std::string StatusDiff(const v1::ListResponse& a,
                              const v1::ListResponse& b) {
  std::string diff;
  google::protobuf::util::MessageDifferencer d;
  d.ReportDifferencesToString(&diff);
  if (d.Compare(a, b)) return "";
  return diff.empty() ? "(differ)" : diff;
}

}  // namespace scoe::testing

#endif  // SCOE_TESTS_TESTING_HUB_CHECKS_H_
