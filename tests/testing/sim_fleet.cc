#include "tests/testing/sim_fleet.h"

#include <algorithm>
#include <chrono>
#include <set>
#include <thread>

#include "absl/strings/str_cat.h"
#include "common/nn/numerics.h"
#include "grpcpp/grpcpp.h"
#include "rpc/transport.h"
#include "worker/server_link.h"

namespace scoe::testing {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

void RunningAnswerer::AddModel(const std::string& job, int64_t version,
                               Model model) {
  models_[{job, version}] = std::move(model);
}

absl::StatusOr<EvalResult> RunningAnswerer::Answer(const WorkUnit& unit) {
  auto it = models_.find({unit.job_id(), unit.eval().model_version()});
  if (it == models_.end()) {
    return absl::FailedPreconditionError(
        absl::StrCat("job ", unit.job_id(), " unit ", unit.unit_id(),
                     ": its model was not fetched"));
  }
  return runner_.RunEval(unit.eval(), it->second);
}

SimFleet::SimFleet(SimFleetOptions options)
    : o_(std::move(options)), to_abandon_(o_.abandon) {
  for (int i = 0; i < o_.evaluators; ++i)
    threads_.emplace_back([this, i]() { Evaluate(i); });
}

SimFleet::~SimFleet() {
  if (!threads_.empty()) Finish();
}

SimTally SimFleet::Finish() {
  stop_ = true;
  // Cancels the long polls in flight every 20 ms until every evaluator has
  // seen stop_ (a poll can start just after a round of cancels).
  std::atomic<bool> joined{false};
  std::thread canceller([this, &joined]() {
    while (!joined.load()) {
      {
        std::lock_guard<std::mutex> lock(mu_);
        for (worker::ServerLink* l : links_) l->CancelLease();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  for (std::thread& t : threads_) t.join();
  joined = true;
  canceller.join();
  threads_.clear();
  std::lock_guard<std::mutex> lock(mu_);
  return std::move(tally_);
}

void SimFleet::Fail(int index, const std::string& what) {
  std::lock_guard<std::mutex> lock(mu_);
  tally_.errors.push_back(absl::StrCat("evaluator ", index, ": ", what));
  failed_ = true;
  stop_ = true;
}

// Registers, then: leases without waiting (the timed call; an empty answer
// is followed by a long poll, not timed), fetches each (job, model version)
// once, answers each unit and hands it in (twice every resend_every-th).
void SimFleet::Evaluate(int index) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(rpc::kMaxMessageBytes);
  args.SetMaxSendMessageSize(rpc::kMaxMessageBytes);
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);  // its own connection
  worker::ServerLink server(
      grpc::CreateCustomChannel(o_.address, grpc::InsecureChannelCredentials(),
                                args),
      "");
  // The same arithmetic as the learner (UnitRunner runs in this process): a
  // worker without a fingerprint gets no units of a pinned job.
  {
    std::lock_guard<std::mutex> lock(mu_);
    links_.insert(&server);
  }
  struct Unlink {
    SimFleet* fleet;
    worker::ServerLink* link;
    ~Unlink() {
      std::lock_guard<std::mutex> lock(fleet->mu_);
      fleet->links_.erase(link);
    }
  } unlink{this, &server};
  // Retried as scoe-worker retries it (a connection refused while many
  // evaluators connect at once). The waits outlast gRPC's first reconnect
  // backoff (about 1 s), within which a retry would fail at once with the
  // same error: 0.25, 0.5, 1, 2 and 2 s.
  auto me =
      server.Register(v1::ROLE_EVALUATOR, absl::StrCat(o_.name_prefix, index),
                      nn::NumericsFingerprint());
  for (int wait_ms = 250, tries = 1;
       tries < 6 && !me.ok() && worker::Retryable(me.status()) && !stop_.load();
       ++tries, wait_ms = std::min(2 * wait_ms, 2000)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(wait_ms));
    me =
        server.Register(v1::ROLE_EVALUATOR, absl::StrCat(o_.name_prefix, index),
                        nn::NumericsFingerprint());
  }
  if (o_.connect_first) {
    std::unique_lock<std::mutex> lock(mu_);
    if (++registered_ == o_.evaluators) all_registered_.notify_all();
    all_registered_.wait_for(lock, std::chrono::seconds(60), [this]() {
      return registered_ >= o_.evaluators || stop_.load();
    });
  }
  if (!me.ok())
    return Fail(index, absl::StrCat("register: ", me.status().message()));
  std::unique_ptr<Answerer> answerer = o_.answerer(index);
  SimTally mine;
  std::set<std::pair<std::string, int64_t>> models;
  int64_t ran = 0;
  while (!stop_.load()) {
    v1::LeaseUnitRequest lreq;
    lreq.set_worker_id(me->worker_id());
    lreq.set_max_units(o_.max_units(index));
    if (o_.max_scenarios > 0) lreq.set_max_scenarios(o_.max_scenarios);
    lreq.set_wait_ms(0);
    const auto t0 = Clock::now();
    auto lease = server.Lease(lreq);
    ++mine.quick_leases;
    if (lease.ok()) {
      (lease->has_unit() ? mine.lease_ms : mine.empty_lease_ms)
          .push_back(MsSince(t0));
    }
    if (lease.ok() && !lease->has_unit()) {
      if (stop_.load()) break;
      lreq.set_wait_ms(o_.long_poll_ms);
      lease = server.Lease(lreq);
      ++mine.long_polls;
    }
    if (!lease.ok()) {
      if (stop_.load()) break;
      return Fail(index, absl::StrCat("lease: ", lease.status().message()));
    }
    for (const worker::LeasedUnit& l : worker::TakeUnits(*lease)) {
      const WorkUnit& unit = l.unit;
      if (!unit.has_eval())
        return Fail(index, "an evaluator got a training unit");
      if (to_abandon_.fetch_sub(1) > 0) {
        ++mine.abandoned;
        continue;
      }
      const auto key =
          std::make_pair(unit.job_id(), unit.eval().model_version());
      if (models.count(key) == 0) {
        auto model = server.GetModel(key.first, key.second);
        ++mine.model_fetches;
        // The job moved on (a re-issued stale unit): let the lease lapse.
        if (!model.ok()) continue;
        answerer->AddModel(key.first, key.second, *std::move(model));
        models.insert(key);
      }
      auto result = answerer->Answer(unit);
      if (!result.ok()) {
        return Fail(index, absl::StrCat("run: ", result.status().message()));
      }
      const int64_t episodes = result->outcomes_size();
      UnitResult r;
      *r.mutable_eval() = *std::move(result);
      v1::CompleteUnitRequest creq = worker::Completion(unit, l.lease_id, r);
      creq.set_worker_id(me->worker_id());
      creq.set_run_seconds(0);
      const int sends =
          o_.resend_every > 0 && ++ran % o_.resend_every == 0 ? 2 : 1;
      for (int k = 0; k < sends; ++k) {
        const auto c0 = Clock::now();
        auto accepted = server.Complete(creq);
        mine.complete_ms.push_back(MsSince(c0));
        if (!accepted.ok()) {
          return Fail(index,
                      absl::StrCat("complete: ", accepted.status().message()));
        }
        if (k == 0 && *accepted) {
          ++mine.accepted[{unit.job_id(), unit.unit_id()}];
          units_.fetch_add(1);
          episodes_.fetch_add(episodes);
        } else if (k == 0) {
          ++mine.first_refused;
        } else {
          ++mine.resent;
          if (!*accepted) ++mine.resent_refused;
        }
      }
    }
  }
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& [unit, n] : mine.accepted) tally_.accepted[unit] += n;
  tally_.resent += mine.resent;
  tally_.resent_refused += mine.resent_refused;
  tally_.first_refused += mine.first_refused;
  tally_.abandoned += mine.abandoned;
  tally_.quick_leases += mine.quick_leases;
  tally_.long_polls += mine.long_polls;
  tally_.model_fetches += mine.model_fetches;
  for (auto [to, from] :
       {std::make_pair(&tally_.lease_ms, &mine.lease_ms),
        std::make_pair(&tally_.empty_lease_ms, &mine.empty_lease_ms),
        std::make_pair(&tally_.complete_ms, &mine.complete_ms)}) {
    to->insert(to->end(), from->begin(), from->end());
  }
}

}  // namespace scoe::testing
