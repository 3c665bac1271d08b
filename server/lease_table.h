// The registered workers and the leases they hold: who is connected, which
// unit each lease names and until when, which leases have expired.
//
// Threading: every method may be called from any thread; all state is behind
// the table's own mutex, held only for the length of a call. The table never
// calls out (into the Hub or anywhere else) with its mutex held. The Hub
// calls in with its jobs mutex held (Hub::mu_ before LeaseTable::mu_, never
// the reverse), except for ExtendLease, which touches only the table. The
// table has no thread: the Hub's reaper calls TakeExpired, because an
// expired lease's unit goes back into its job's queue, which the Hub owns.
// Deadlines and last calls are times of the table's clock.
#ifndef SCOE_SERVER_LEASE_TABLE_H_
#define SCOE_SERVER_LEASE_TABLE_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "common/base/clock.h"
#include "proto/scoe_service.pb.h"

namespace scoe {

class LeaseTable final {
 public:
  // `lease`: how long a lease lasts without Extend, measured on `clock`
  // (not owned; it must outlive the table).
  explicit LeaseTable(absl::Duration lease, Clock* clock = Clock::Real());
  LeaseTable(const LeaseTable&) = delete;
  LeaseTable& operator=(const LeaseTable&) = delete;

  absl::Duration lease() const { return lease_; }

  // What the Hub needs to know of a worker.
  struct WorkerInfo {
    v1::Role role = v1::ROLE_UNSPECIFIED;
    std::string name;
    // RegisterRequest.numerics_fingerprint; empty for old workers.
    std::string numerics;
  };
  struct Lease {
    std::string job_id;
    int64_t unit_id = 0;
    std::string worker_id;
    absl::Time deadline;
  };

  // Checks the request, registers the worker and logs it; returns its id.
  absl::StatusOr<std::string> Register(const v1::RegisterRequest& req,
                                       const std::string& peer);
  // The worker, or nullopt if it is not registered.
  std::optional<WorkerInfo> Find(const std::string& worker_id);
  // Records that the worker called in at `now` (if it is registered).
  void Seen(const std::string& worker_id, absl::Time now);
  // True the first time `why` is noted for the worker (to log a refusal
  // once).
  bool FirstRefusal(const std::string& worker_id, const std::string& why);
  // Workers of `role` seen within the last lease period + 10 s.
  int Connected(v1::Role role, absl::Time now);
  // The numerics fingerprints of the connected learners, one per learner.
  std::vector<std::string> ConnectedLearnerNumerics(absl::Time now);
  // Every registered worker, in id order, as the Lab shows it.
  struct WorkerView {
    std::string worker_id;
    WorkerInfo info;
    absl::Duration since_seen;
    bool connected = false;
    int leases_held = 0;
  };
  std::vector<WorkerView> Workers(absl::Time now);

  // A new lease on the unit, for one lease period from now; returns its id.
  int64_t Issue(const std::string& job_id, int64_t unit_id,
                const std::string& worker_id);
  // ExtendLease: notes the worker, moves the lease's deadline one lease
  // period from now.
  absl::Status Extend(const std::string& worker_id, int64_t lease_id);
  // Forgets a lease (its unit is done).
  void Release(int64_t lease_id);
  // Forgets every lease of the job.
  void DropJob(const std::string& job_id);
  // Removes and returns the leases whose deadline is not after `now`, in
  // order of lease id.
  std::vector<std::pair<int64_t, Lease>> TakeExpired(absl::Time now);

 private:
  struct Worker {
    WorkerInfo info;
    absl::Time last_seen;
    // Refusals of this worker the server has logged (once each).
    absl::flat_hash_set<std::string> refusals_logged;
  };
  bool IsConnected(const Worker& w, absl::Time now) const;

  const absl::Duration lease_;
  Clock* const clock_;
  // Distinguishes this server process from earlier ones on the same data
  // directory, so a worker id handed out before a restart never names a
  // worker registered after it.
  const std::string incarnation_;
  absl::Mutex mu_;
  std::map<std::string, Worker> workers_ ABSL_GUARDED_BY(mu_);
  int64_t next_worker_ ABSL_GUARDED_BY(mu_) = 1;
  std::map<int64_t, Lease> leases_ ABSL_GUARDED_BY(mu_);
  int64_t next_lease_ ABSL_GUARDED_BY(mu_) = 1;
};

}  // namespace scoe

#endif  // SCOE_SERVER_LEASE_TABLE_H_
