// Simulated evaluators, for the load test (tests/integration/load_test.cc)
// and the capacity bench (bench/capacity_bench.cc): threads of this process,
// each with its own channel and TCP connection, that register with this
// binary's numerics, lease, fetch each model once and hand results in
// through the worker's own calls (worker/server_link.h), one unit at a time
// and without pipelining, so that every round trip is timed as it is. What a
// unit's result is, is the caller's (an Answerer per evaluator: run it, or
// look it up in a recording). gtest-free: errors are collected, and the
// first one stops the whole fleet.
//
// Threading: the fleet's methods may be called from any thread; each
// Answerer is used by its own evaluator's thread only.
#ifndef SCOE_TESTS_TESTING_SIM_FLEET_H_
#define SCOE_TESTS_TESTING_SIM_FLEET_H_

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "common/runner/unit_runner.h"
#include "proto/dqn.pb.h"
#include "proto/job.pb.h"
#include "worker/server_link.h"
#include "worker/worker.h"

namespace scoe::testing {

// How one simulated evaluator computes a unit's result.
class Answerer {
 public:
  virtual ~Answerer() = default;
  // Model version `version` of `job`, the first time a unit of this
  // evaluator names it.
  virtual void AddModel(const std::string& job, int64_t version,
                        Model model) = 0;
  // The result of the evaluation unit `unit`.
  virtual absl::StatusOr<EvalResult> Answer(const WorkUnit& unit) = 0;
};

// Runs each unit with a UnitRunner on the model it names (kept for as long as
// the evaluator lives): a real evaluation, as scoe-worker's.
class RunningAnswerer final : public Answerer {
 public:
  void AddModel(const std::string& job, int64_t version, Model model) override;
  absl::StatusOr<EvalResult> Answer(const WorkUnit& unit) override;

 private:
  // Units of several jobs: UnitRunner checks the weights themselves.
  UnitRunner runner_;
  std::map<std::pair<std::string, int64_t>, Model> models_;
};

struct SimFleetOptions {
  // The server, HOST:PORT (no TLS, no token).
  std::string address;
  // How many evaluators (threads). Default 1.
  int evaluators = 1;
  // Register's name of evaluator i: name_prefix + i. Default "sim-".
  std::string name_prefix = "sim-";
  // LeaseUnitRequest.max_units of evaluator i. Default 16 for all.
  std::function<int(int)> max_units = [](int) { return 16; };
  // LeaseUnitRequest.max_scenarios. 0 (default): not sent.
  int max_scenarios = 0;
  // wait_ms of the long poll that follows a lease without wait that came
  // back empty. Default: scoe-worker's (worker::kLongPollMs, 10 s); Finish
  // cancels the polls in flight.
  int long_poll_ms = worker::kLongPollMs;
  // Every resend_every-th unit an evaluator runs is handed in twice (the
  // server must refuse the second). 0 (default): never.
  int resend_every = 0;
  // The fleet's first `abandon` leased units are never run nor handed in
  // (their leases must expire). Default 0.
  int abandon = 0;
  // Every evaluator registers, then waits (up to 60 s) until all have
  // registered before its first lease: a fleet that is connected when work
  // comes, rather than hundreds of connections and registrations arriving
  // with the first leases. Default false.
  bool connect_first = false;
  // The Answerer of evaluator i. Required.
  std::function<std::unique_ptr<Answerer>(int)> answerer;
};

// What the evaluators saw, merged once they have stopped.
struct SimTally {
  // Every unit (job, unit id) whose first completion was accepted, and how
  // many times.
  std::map<std::pair<std::string, int64_t>, int> accepted;
  int64_t resent = 0;          // deliberate second completions
  int64_t resent_refused = 0;  // ... answered accepted = false
  int64_t first_refused = 0;   // first completions answered accepted = false
  int64_t abandoned = 0;
  // Round trips, in ms: LeaseUnit calls without wait that returned a unit
  // and those that returned none; every CompleteUnit call.
  std::vector<double> lease_ms, empty_lease_ms, complete_ms;
  // Calls made, by kind: LeaseUnit without wait, LeaseUnit long polls,
  // GetModel (CompleteUnit calls are complete_ms.size()).
  int64_t quick_leases = 0, long_polls = 0, model_fetches = 0;
  std::vector<std::string> errors;
};

class SimFleet {
 public:
  // Starts the evaluators.
  explicit SimFleet(SimFleetOptions options);
  // Stops and joins them if Finish was not called.
  ~SimFleet();
  SimFleet(const SimFleet&) = delete;
  SimFleet& operator=(const SimFleet&) = delete;

  // Units whose first completion was accepted so far, and their episodes.
  int64_t units() const { return units_.load(); }
  int64_t episodes() const { return episodes_.load(); }
  // Whether an evaluator met an error (which stopped the fleet).
  bool failed() const { return failed_.load(); }

  // Stops every evaluator (after the unit in hand), joins them and returns
  // what they saw. Call once.
  SimTally Finish();

 private:
  void Evaluate(int index);
  void Fail(int index, const std::string& what);

  const SimFleetOptions o_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> failed_{false};
  std::atomic<int> to_abandon_;
  std::atomic<int64_t> units_{0}, episodes_{0};
  std::mutex mu_;
  SimTally tally_;  // guarded by mu_
  // The evaluators' links to the server, for Finish to cancel their long
  // polls. Guarded by mu_.
  std::set<worker::ServerLink*> links_;
  // Evaluators that have registered (or failed to), for connect_first.
  int registered_ = 0;  // guarded by mu_
  std::condition_variable all_registered_;
  std::vector<std::thread> threads_;
};

}  // namespace scoe::testing

#endif  // SCOE_TESTS_TESTING_SIM_FLEET_H_
