// The worker of scoe-worker as a library: pulls units from scoe-server and
// runs them. A learner runs training units (the learner state travels with
// the unit, so the worker keeps nothing between units); an evaluator runs
// greedy evaluation units with the lockstep engine, fetching each model
// version once (a small cache).
//
// The loop: lease -> run -> complete, pipelined: evaluators hold the next
// lease (depth, default 1) while a unit runs, take several small units per
// lease response (lease_units, lease_scenarios) and hand results in from a
// second thread; a third keeps every held lease extended. Learners default
// to depth 0 (a training unit exists only once the previous one is in).
// While the server is unreachable it retries with exponential backoff, and
// registers again when the server no longer knows it. It registers with its
// numerics fingerprint, and logs once why a job refuses it (a job serves one
// fingerprint only; docs/distributed.md, "Mixed fleets").
//
// Threading: Run blocks its caller (which runs the units) and starts the
// leaser, completer and extender threads, joined before it returns. Stop and
// the resend hooks may be called from any thread and from a signal handler
// (they only touch lock-free atomics); the worker polls them at least every
// 100 ms.
#ifndef SCOE_WORKER_WORKER_H_
#define SCOE_WORKER_WORKER_H_

#include <atomic>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "common/base/log.h"
#include "proto/scoe_service.pb.h"
#include "rpc/transport.h"
#include "worker/backoff.h"
#include "worker/model_cache.h"
#include "worker/server_link.h"
#include "worker/unit_executor.h"

namespace scoe::worker {

// How long an idle worker's LeaseUnit waits on the server for work (the
// server answers as soon as a unit is queued, so the wait costs no latency;
// a stop cancels it). Each idle worker makes a call every 10 s instead of
// every second: at 64 idle evaluators, 6 calls a second instead of 64.
inline constexpr int kLongPollMs = 10000;

struct WorkerOptions {
  // The server, its TLS and the token (rpc/transport.h).
  rpc::ClientOptions client;
  // ROLE_LEARNER or ROLE_EVALUATOR. Required.
  v1::Role role = v1::ROLE_UNSPECIFIED;
  // The worker's name in the server's logs and in its own. Empty: host:pid.
  std::string name;
  // Stop after this many units, 1..1000000000. Not given: never.
  std::optional<int64_t> max_units;
  // Learner role: 2 runs the target network's forward pass on a second core
  // (bit-identical to 1). 1..2; not given: 2.
  std::optional<int> train_threads;
  // Units leased beyond the one running (pipelining), 0..16. Not given: the
  // role's default (1 for evaluators, 0 for learners: a training unit only
  // exists once the previous one is handed in).
  std::optional<int> depth;
  // Evaluators: at most this many units (1..64, default 16), and about this
  // many scenarios (1..1000000, default 1000), per LeaseUnit response
  // (several small units per round trip).
  std::optional<int> lease_units;
  std::optional<int> lease_scenarios;
  // Test hook: the fingerprint sent in Register instead of this binary's own
  // (nn::NumericsFingerprint()), to play a worker with other numerics. The
  // arithmetic itself is unchanged. Empty: the real one.
  std::string numerics_override;
  // Test hook: enables ResendNow / ResendLate.
  bool test_resend = false;
};

class Worker {
 public:
  // Checks `options` (an error names the field), reads the token and makes
  // the channel. Does not contact the server.
  static absl::StatusOr<std::unique_ptr<Worker>> Create(WorkerOptions options);
  ~Worker();
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  // Leases, runs and hands in units until max_units are done, Stop, or the
  // server refuses this worker. OK, or the refusal (already logged). Call
  // once.
  absl::Status Run();

  // The first call stops leasing and lets the units in hand finish and be
  // handed in; the second abandons them (their leases simply expire on the
  // server). Async-signal-safe.
  void Stop() { stops_.fetch_add(1); }

  // Test hook (options.test_resend): the next accepted completion is sent
  // once more at once (a duplicate), or two lease periods later (late: its
  // lease is long gone). The server must ignore both. Async-signal-safe.
  void ResendNow() { resend_now_.fetch_add(1); }
  void ResendLate() { resend_late_.fetch_add(1); }

 private:
  Worker(WorkerOptions o, std::shared_ptr<grpc::Channel> channel,
         std::string token);

  bool Stopping() const { return stops_.load() >= 1; }
  bool Abandoning() const { return stops_.load() >= 2; }
  const char* RoleName() const;

  // The threads (worker.cc, worker_threads.cc).
  bool Register();
  void LeaseLoop();
  void ExtendLoop();
  void CompleteLoop();
  void ResendLoop();
  // Waits up to `d` for the extender and resender to be told to stop; true
  // if they were.
  bool StopsWithin(absl::Duration d) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // The request that hands the unit's result in, or why it was not run.
  absl::StatusOr<v1::CompleteUnitRequest> RunUnit(const LeasedUnit& h);
  // True if the server accepted the result (false: ignored or dropped).
  bool Complete(const v1::CompleteUnitRequest& req);
  // Queues a resend of `req` if the test hook asked for one.
  void MaybeQueueResend(const v1::CompleteUnitRequest& req)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  std::string WorkerId();
  // Run returns `s`.
  void Fail(absl::Status s);
  // The service's log format (common/base/log.h), as "scoe-worker <name>".
  template <typename... Args>
  void Log(const absl::FormatSpec<Args...>& format, const Args&... args) const {
    LogLine(absl::StrCat("scoe-worker ", o_.name),
            absl::StrFormat(format, args...));
  }

  const WorkerOptions o_;
  const int depth_;
  const std::string numerics_;  // sent in Register
  ServerLink server_;
  ModelCache models_;
  UnitExecutor executor_;  // the runner thread's
  std::atomic<int> stops_{0};
  std::atomic<int> resend_now_{0};
  std::atomic<int> resend_late_{0};
  Backoff lease_backoff_;  // the leaser's
  // LeaseUnitResponse.refusals already logged (the leaser's).
  std::set<std::string> refusals_logged_;

  absl::Mutex mu_;
  std::string worker_id_ ABSL_GUARDED_BY(mu_);
  std::deque<LeasedUnit> ready_ ABSL_GUARDED_BY(mu_);  // leased, not started
  bool running_ ABSL_GUARDED_BY(mu_) = false;
  std::deque<v1::CompleteUnitRequest> to_complete_ ABSL_GUARDED_BY(mu_);
  int completing_ ABSL_GUARDED_BY(mu_) = 0;
  // The lease of every unit leased and not yet handed in, and when it was
  // leased or last extended (for the extender).
  std::map<int64_t, absl::Time> held_ ABSL_GUARDED_BY(mu_);
  // The server's lease duration (RegisterResponse.lease_ms).
  int64_t lease_ms_ ABSL_GUARDED_BY(mu_) = 30000;
  bool leasing_done_ ABSL_GUARDED_BY(mu_) = false;
  bool runner_done_ ABSL_GUARDED_BY(mu_) = false;
  bool extender_stop_ ABSL_GUARDED_BY(mu_) = false;
  absl::Status error_ ABSL_GUARDED_BY(mu_);
  // The test hook's resends, in the order they are due.
  struct Resend {
    absl::Time due;
    const char* kind;
    v1::CompleteUnitRequest req;
  };
  std::deque<Resend> resends_ ABSL_GUARDED_BY(mu_);
};

}  // namespace scoe::worker

#endif  // SCOE_WORKER_WORKER_H_
