// The server's data directory: where each job's files live, reading them at
// startup, and writing them behind the caller's back on one thread, in the
// order they were queued.
//
// Threading: every method may be called from any thread. The write queue is
// guarded by the store's own mutex, held only briefly by callers (the Hub
// calls in with its jobs mutex held: Hub::mu_ before JobStore::mu_, never the
// reverse) and released by the writer while a file is written. Reads
// (ReadMeta, ReadCheckpoint[Only], ReadSweep, ReadResults) and ForgetRun touch
// only
// files and take no lock. The writer thread runs from StartWriter until
// Shutdown, then drains what is queued and exits; Join waits for it.
//
// Data directory layout:
//   jobs/<job id>/meta.pb          JobMeta: state, error, submission time,
//                                  wall seconds, the numerics fingerprint
//                                  the job is pinned to (and the spec of a
//                                  sweep job)
//   jobs/<job id>/spec.textproto   the resolved JobSpec as text (for people;
//                                  the server does not read it back)
//   jobs/<job id>/checkpoint.pb    JobCheckpoint at the last phase boundary,
//                                  learner removed
//   jobs/<job id>/learner-<v>.pb   the LearnerState of model version v
//                                  (written only when the version changes;
//                                  the checkpoint names v)
//   jobs/<job id>/results/         WriteResults output once the job has
//                                  succeeded
//   sweeps/<sweep id>.pb           SweepRecord: the sweep file, its axes and
//                                  its jobs' ids
#ifndef SCOE_SERVER_JOB_STORE_H_
#define SCOE_SERVER_JOB_STORE_H_

#include <cstdint>
#include <deque>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "proto/scoe_service.pb.h"
#include "proto/sweep.pb.h"

namespace scoe {

class JobStore final {
 public:
  explicit JobStore(std::string data_dir);
  // Shuts the writer down and joins it (after draining).
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  // Creates the data directory, jobs/ and sweeps/ if they are missing.
  absl::Status Open();
  void StartWriter();
  // Wakes the writer: it writes what is queued, then exits.
  void Shutdown();
  void Join();

  // The names under jobs/ and the paths of the sweeps/*.pb files.
  std::vector<std::string> JobIds() const;
  std::vector<std::string> SweepPaths() const;
  std::string JobDir(const std::string& id) const;
  std::string ResultsDir(const std::string& id) const;
  absl::Status MakeJobDir(const std::string& id) const;

  absl::Status ReadMeta(const std::string& id, v1::JobMeta* meta) const;
  // The checkpoint with the learner state it names put back in.
  absl::Status ReadCheckpoint(const std::string& id, JobCheckpoint* cp) const;
  // The checkpoint alone, without the learner state it names (what the Lab
  // shows of a finished job).
  absl::Status ReadCheckpointOnly(const std::string& id,
                                  JobCheckpoint* cp) const;
  absl::Status ReadSweep(const std::string& path, SweepRecord* rec) const;
  // The files of a succeeded job's results directory (written once, before
  // the job was marked succeeded).
  absl::StatusOr<v1::FetchResultsResponse> ReadResults(
      const std::string& id) const;

  // Queued writes.
  void SaveMeta(const std::string& id, const v1::JobMeta& meta);
  void SaveSpec(const std::string& id, const JobSpec& spec);
  // Writes `cp` without its learner state, and the learner state (~3.3 MB)
  // only if its version is not `learner_saved` (-1: none yet); the old
  // learner file goes once the checkpoint naming the new one is down.
  // Returns the version of the learner file the checkpoint names.
  int64_t SaveCheckpoint(const std::string& id, JobCheckpoint cp,
                         int64_t learner_saved);
  void SaveSweep(const SweepRecord& rec);
  // Deletes a job's checkpoint and learner files now (a sweep job queued to
  // run again from the start).
  void ForgetRun(const std::string& id) const;

  // How many writes have been queued so far; WaitForWrites(ticket) returns
  // once that many are on disk (at once if the writer is not running).
  int64_t WriteTicket();
  void WaitForWrites(int64_t ticket);

 private:
  struct Write {
    std::string path, data, unlink_after;
  };
  void QueueWrite(std::string path, std::string data,
                  std::string unlink_after = "");
  void WriteLoop();

  const std::string data_dir_;
  absl::Mutex mu_;
  absl::CondVar write_cv_;  // a write was queued, done, or shutdown
  bool shutdown_ ABSL_GUARDED_BY(mu_) = false;
  bool writer_running_ ABSL_GUARDED_BY(mu_) = false;
  std::deque<Write> writes_ ABSL_GUARDED_BY(mu_);
  int64_t writes_queued_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t writes_done_ ABSL_GUARDED_BY(mu_) = 0;
  std::thread writer_;
};

}  // namespace scoe

#endif  // SCOE_SERVER_JOB_STORE_H_
