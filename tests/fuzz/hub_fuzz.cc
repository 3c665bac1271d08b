// Fuzzes the server's request handling: a fresh Hub (in a temporary data
// directory) with one small running job and a registered learner and
// evaluator, then a sequence of Submit, LeaseUnit and CompleteUnit calls
// built from the fuzz bytes. A CompleteUnit starts from nothing, from the
// identity of a leased unit, or from the real result of running that unit,
// and the fuzz bytes are merged over it: anything from a slightly corrupted
// honest result to an arbitrary message.
//
// Invariants (tests/testing/hub_checks.h, shared with the wire tests of
// tests/server/rpc_input_test.cc): a refused call gets a clear status (expected
// code, message) and leaves every job's state as it was (JobStatus of every
// job, wall clock aside); an ignored duplicate completion changes only the
// duplicate count; after a corrupted result is refused, the honest result of
// the same unit is still accepted; an accepted Submit adds exactly one running
// job.
//
// The harness caps the fields that make a submission expensive (test-set
// size, population, episodes, replay buffer, network width) so that an input
// runs in milliseconds; values below the caps, zero and negative ones
// included, reach validation as the fuzzer wrote them.
#include <fuzzer/FuzzedDataProvider.h>
#include <stdlib.h>

#include <climits>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "common/runner/unit_runner.h"
#include "server/hub.h"
#include "tests/fuzz/fuzz_check.h"
#include "tests/testing/hub_checks.h"
#include "tests/testing/temp_dir.h"

namespace {

using namespace scoe;

void CapCost(JobSpec* s) {
  // Unset fields take the preset's (or default) values: make those small.
  JobSpec tiny = testing::TinyJobSpec();
  tiny.MergeFrom(*s);
  *s = tiny;
  if (s->episodes() > 16) s->set_episodes(16);
  if (s->ga().mu() > 8) s->mutable_ga()->set_mu(8);
  if (s->ga().lambda() > 8) s->mutable_ga()->set_lambda(8);
  if (s->ga().generations() > 2) s->mutable_ga()->set_generations(2);
  if (s->eval().test_count() > 8) s->mutable_eval()->set_test_count(8);
  if (s->eval().hardest_count() > 8) s->mutable_eval()->set_hardest_count(8);
  DqnConfig* d = s->mutable_dqn();
  if (d->replay_capacity() > 256) d->set_replay_capacity(256);
  if (d->batch_size() > 8) d->set_batch_size(8);
  NetworkSpec* n = d->mutable_network();
  if (n->filters() > 8) n->set_filters(8);
  if (n->dense_units() > 16) n->set_dense_units(16);
  if (n->conv_layers() > 3) n->set_conv_layers(3);
  if (s->layout().max_steps() > 200) s->mutable_layout()->set_max_steps(200);
}

v1::ListResponse Snapshot(Hub& hub) {
  return testing::StableStatuses(hub.List());
}

bool Same(const v1::ListResponse& a, const v1::ListResponse& b) {
  return testing::StatusDiff(a, b).empty();
}

using testing::WithoutDuplicates;

// In memory where it can be (each input rewrites the data directory), and
// removed when the fuzzer exits.
const std::string& Root() {
  static const TempDir root(
      "scoe-hub-fuzz-",
      std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "");
  FUZZ_CHECK(root.ok());
  return root.path();
}

struct Held {
  v1::LeaseUnitResponse lease;
  std::string worker;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  const std::string dir = Root() + "/data";
  std::filesystem::remove_all(dir);
  HubOptions options;
  options.data_dir = dir;
  options.lease = absl::Seconds(3600);  // no lease expires during an input
  {
    Hub hub(options);
    FUZZ_CHECK(hub.Start().ok());
    v1::SubmitRequest first;
    *first.mutable_spec() = testing::TinyJobSpec();
    FUZZ_CHECK(hub.Submit(first).ok());
    std::string workers[2];
    for (int role = 0; role < 2; ++role) {
      v1::RegisterRequest reg;
      reg.set_role(role == 0 ? v1::ROLE_LEARNER : v1::ROLE_EVALUATOR);
      reg.set_name("fuzz");
      auto r = hub.Register(reg, "fuzz");
      FUZZ_CHECK(r.ok());
      workers[role] = r->worker_id();
    }
    UnitRunner runner;
    std::vector<Held> held;
    std::set<std::pair<std::string, int64_t>> completed;  // accepted units

    for (int op = 0; op < 12 && in.remaining_bytes() > 0; ++op) {
      const v1::ListResponse before = Snapshot(hub);
      switch (in.ConsumeIntegralInRange<int>(0, 2)) {
        case 0: {
          v1::SubmitRequest req;
          const std::string bytes = in.ConsumeRandomLengthString(512);
          if (!req.mutable_spec()->ParseFromString(bytes)) break;
          CapCost(req.mutable_spec());
          auto r = hub.Submit(req);
          if (!r.ok()) {
            fuzz::ExpectRefusal(r.status(),
                                {absl::StatusCode::kInvalidArgument});
            FUZZ_CHECK(Same(before, Snapshot(hub)));
          } else {
            const v1::ListResponse after = Snapshot(hub);
            FUZZ_CHECK(after.jobs_size() == before.jobs_size() + 1);
            FUZZ_CHECK(after.jobs(after.jobs_size() - 1).job_id() ==
                       r->job_id());
          }
          break;
        }
        case 1: {
          v1::LeaseUnitRequest req;
          const int who = in.ConsumeIntegralInRange<int>(0, 2);
          req.set_worker_id(who < 2 ? workers[who]
                                    : in.ConsumeRandomLengthString(24));
          // Positive waits only block when nothing is queued: skip them.
          req.set_wait_ms(in.ConsumeBool() ? 0
                                           : in.ConsumeIntegralInRange<int32_t>(
                                                 INT32_MIN, -1));
          auto r = hub.LeaseUnit(req);
          if (!r.ok()) {
            fuzz::ExpectRefusal(r.status(), {absl::StatusCode::kInvalidArgument,
                                             absl::StatusCode::kNotFound});
            FUZZ_CHECK(Same(before, Snapshot(hub)));
          } else if (r->has_unit()) {
            held.push_back({*r, req.worker_id()});
          }
          break;
        }
        case 2: {
          v1::CompleteUnitRequest req;
          const int base = in.ConsumeIntegralInRange<int>(0, 2);
          bool honest = false;
          if (base > 0 && !held.empty()) {
            const Held& h =
                held[in.ConsumeIntegralInRange<size_t>(0, held.size() - 1)];
            const WorkUnit& u = h.lease.unit();
            req.set_worker_id(h.worker);
            req.set_lease_id(h.lease.lease_id());
            UnitResult* res = req.mutable_result();
            res->set_job_id(u.job_id());
            res->set_unit_id(u.unit_id());
            if (base == 2 && u.has_train()) {
              auto t = runner.RunTrain(u.train());
              FUZZ_CHECK(t.ok());
              *res->mutable_train() = *t;
              honest = true;
            } else if (base == 2) {
              v1::GetModelRequest m;
              m.set_job_id(u.job_id());
              m.set_version(u.eval().model_version());
              auto model = hub.GetModel(m);
              if (model.ok()) {
                auto e = runner.RunEval(u.eval(), model->model());
                FUZZ_CHECK(e.ok());
                *res->mutable_eval() = *e;
                honest = true;
              }
            }
          }
          const v1::CompleteUnitRequest pristine = req;
          const std::string bytes = in.ConsumeRandomLengthString(4096);
          if (!req.MergeFromString(bytes)) req = pristine;
          auto r = hub.CompleteUnit(req);
          if (r.ok() && r->accepted()) {
            completed.insert({req.result().job_id(), req.result().unit_id()});
          }
          if (!r.ok()) {
            fuzz::ExpectRefusal(r.status(),
                                {absl::StatusCode::kInvalidArgument,
                                 absl::StatusCode::kNotFound,
                                 absl::StatusCode::kFailedPrecondition});
            FUZZ_CHECK(Same(before, Snapshot(hub)));
            if (honest) {
              // Still outstanding unless completed before or its job ended.
              const auto key = std::make_pair(pristine.result().job_id(),
                                              pristine.result().unit_id());
              auto job = hub.Get(key.first);
              FUZZ_CHECK(job.ok());
              auto retry = hub.CompleteUnit(pristine);
              FUZZ_CHECK(retry.ok());
              FUZZ_CHECK(retry->accepted() || completed.count(key) > 0 ||
                         job->state() != v1::JOB_STATE_RUNNING);
              if (retry->accepted()) completed.insert(key);
            }
          } else if (!r->accepted()) {
            FUZZ_CHECK(Same(WithoutDuplicates(before),
                            WithoutDuplicates(Snapshot(hub))));
          }
          break;
        }
      }
    }
    hub.Shutdown();
  }
  std::filesystem::remove_all(dir);
  return 0;
}
