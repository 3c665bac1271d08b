// The server's data directory: where each job's files live, reading them at
// startup, and writing them behind the caller's back on one thread, in the
// order they were queued.
//
// Threading: every method may be called from any thread. The write queue and
// the stalls are guarded by the store's own mutex, held only briefly by
// callers (the Hub calls in with its jobs mutex held: Hub::mu_ before
// JobStore::mu_, never the reverse) and released by the writer while a file
// is written. Reads (ReadMeta, LoadCheckpoint, ReadCheckpointOnly, ReadSweep,
// ReadResults) and ForgetRun touch only files and take no lock. The writer
// thread runs from StartWriter until Shutdown, then drains what is queued
// (one last try for a stalled write) and exits; Join waits for it.
//
// Failed writes: the writes of one job (or one sweep) land in the order they
// were queued. When one fails (disk full, I/O error) it stays at the head of
// its job's writes, the job is stalled (Stalls(): which file, the error,
// since when) and the writer tries it again after the delays of its
// RetryPolicy (default every 1 s), measured on its Clock, while it goes on
// with other jobs' writes; the first success clears the stall. Nothing already
// on disk is damaged: WriteFileAtomic leaves the old file in place, and a later
// write of the job (a checkpoint naming a learner file that is not down) never
// overtakes the failed one.
//
// Every binary file is a v1::SealedFile (sealed_file.h), checked when read.
// Data directory layout:
//   jobs/<job id>/meta.pb          JobMeta: state, error, submission time,
//                                  wall seconds, the numerics fingerprint
//                                  the job is pinned to (and the spec of a
//                                  sweep job)
//   jobs/<job id>/spec.textproto   the resolved JobSpec as text (for people;
//                                  the server does not read it back)
//   jobs/<job id>/checkpoint.pb    JobCheckpoint at a phase boundary (the
//                                  Hub's cadence: every few seconds or
//                                  units, and at the job's end), learner
//                                  removed; its log_seq names the last
//                                  result it includes
//   jobs/<job id>/results-<seq>.log  the job's result log
//                                  (server/result_log.h): every result it
//                                  accepted since the segment before the
//                                  checkpoint's; a new segment starts with
//                                  each checkpoint and the older ones are
//                                  removed once it is down
//   jobs/<job id>/checkpoint.prev.pb  the checkpoint before it (a hard link
//                                  made just before checkpoint.pb is
//                                  replaced): what a restart falls back to
//                                  when checkpoint.pb or its learner file is
//                                  damaged
//   jobs/<job id>/learner-<v>.pb   the LearnerState of model version v
//                                  (written only when the version changes;
//                                  the checkpoints name v; the files neither
//                                  names are removed once checkpoint.pb is
//                                  down)
//   jobs/<job id>/results/         WriteResults output once the job has
//                                  succeeded
//   sweeps/<sweep id>.pb           SweepRecord: the sweep file, its axes and
//                                  its jobs' ids
#ifndef SCOE_SERVER_JOB_STORE_H_
#define SCOE_SERVER_JOB_STORE_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "common/base/clock.h"
#include "common/base/retry_policy.h"
#include "proto/scoe_service.pb.h"
#include "proto/sweep.pb.h"

namespace scoe {

class JobStore final {
 public:
  // `retry`: how long the writer waits before trying a failed write again;
  // `clock` (not owned, outlives the store): what it measures that on.
  explicit JobStore(std::string data_dir, RetryPolicy retry = RetryPolicy(),
                    Clock* clock = Clock::Real());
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
  // The checkpoint with the learner state it names put back in: from
  // checkpoint.pb, or, when it or its learner file is missing or damaged,
  // from checkpoint.prev.pb. A damaged checkpoint.pb is renamed
  // checkpoint.pb.damaged (so that it never becomes the previous one) and
  // each problem met is added to `*damaged` (naming the file). DataLoss
  // naming every file tried when neither is good.
  absl::Status LoadCheckpoint(const std::string& id, JobCheckpoint* cp,
                              std::vector<std::string>* damaged) const;
  // The checkpoint alone, without the learner state it names (what the Lab
  // shows of a finished job); checkpoint.prev.pb if checkpoint.pb is bad.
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
  // Appends the result (`result_bytes`: a serialized UnitResult) to the
  // job's result log as record `seq` (1, 2, ... in the order the job
  // accepted them). Group commit: records queued while the writer is busy
  // with an earlier append of the same segment join one batch, written with
  // one fdatasync. `durable` runs once, on the writer's thread and with no
  // lock held: OK once the record is on disk; else, at once, the error of
  // the job's failing write it is queued behind (its own batch's or an
  // earlier write's: the record stays queued and is written once that
  // goes through, like any write) or UNAVAILABLE when nothing will write
  // it (shut down).
  // `learner_version` > 0: a training result without its learner state,
  // written before it by SaveLearner (ResultLogRecord.learner_version).
  void AppendResult(const std::string& id, int64_t seq,
                    std::string result_bytes, int64_t learner_version,
                    std::function<void(absl::Status)> durable);
  // Queues the learner state of model version `version` as the job's
  // learner file (learner-<version>.pb), written before anything of the job
  // queued after it: a training result's record that names it, and the
  // checkpoints, which then do not write it again (SaveCheckpoint's
  // `learner_on_disk`).
  void SaveLearner(const std::string& id, int64_t version,
                   std::shared_ptr<const LearnerState> learner);
  // The job's learner file of `version`, as SaveLearner wrote it.
  absl::Status LoadLearner(const std::string& id, int64_t version,
                           LearnerState* learner) const;
  // Results appended from now on go to a new segment starting at
  // `next_seq` (a restarted job's, after its log was replayed).
  void StartResultLog(const std::string& id, int64_t next_seq);
  // Deletes the job's result log files now (a log that cannot be replayed).
  void RemoveResultLog(const std::string& id) const;
  // Appends written (each one fdatasync) and records in them, so far.
  int64_t LogAppends();
  int64_t LogRecords();

  // Writes `cp` without its learner state, and the learner state (~3.3 MB)
  // only if its version is not `learner_saved` (-1: none yet), the version
  // the checkpoint queued before names. The old checkpoint.pb becomes
  // checkpoint.prev.pb just before the new one replaces it; once it is down,
  // learner files named by neither are removed. Returns the version of the
  // learner file the checkpoint names. `learner`, when set, is that state
  // (shared, immutable) instead of cp.learner(): the writer serialises it, so
  // the caller neither copies nor serialises its megabytes.
  // `next_seq`: the seq of the job's next result; cp.log_seq() must be the
  // one before it (the checkpoint includes every result logged so far).
  // Results appended after this call go to a new segment, and once the
  // checkpoint is down the segments before it are removed.
  // `learner_on_disk`: the learner file of cp's version is queued already
  // (SaveLearner), so it is not written again. Learner files of versions
  // after cp's (training results logged after it) are kept.
  int64_t SaveCheckpoint(const std::string& id, JobCheckpoint cp,
                         int64_t learner_saved,
                         std::shared_ptr<const LearnerState> learner = nullptr,
                         int64_t next_seq = 1, bool learner_on_disk = false);
  void SaveSweep(const SweepRecord& rec);
  // Deletes a job's checkpoint, learner and result log files now (a sweep job
  // queued to run again from the start).
  void ForgetRun(const std::string& id) const;

  // How many writes have been queued so far; WaitForWrites(ticket) returns
  // OK once the first `ticket` are on disk (at once if the writer is not
  // running), or the error of a stalled one among them (DataLoss naming the
  // file; the write is still retried).
  int64_t WriteTicket();
  absl::Status WaitForWrites(int64_t ticket);
  // Checkpoints and metas are coalesced: one queued while an older one of
  // the same file waits (not yet being written, with nothing but other
  // coalescable writes of its job after it) replaces that one's content in
  // place, so a writer that falls behind a job's phase boundaries writes
  // only the newest. How many writes were replaced so; never changes what
  // the disk ends with.
  int64_t Coalesced();

  // A job (or sweep) whose next write keeps failing.
  struct Stall {
    std::string file;   // the file being written
    std::string error;  // the last attempt's error
    absl::Time since;   // the first failed attempt
    int attempts = 0;   // failed attempts so far
  };
  // The stalls now, by job id ("sweep:<id>" for a sweep record).
  std::map<std::string, Stall> Stalls();

 private:
  struct Write {
    int64_t seq = 0;  // 1, 2, ... in queue order (WriteTicket)
    std::string key;  // job id or "sweep:<id>": one key's writes stay in order
    std::string path, data;
    // When set, the content is SealMessage(*message), made by the writer (so
    // a write that is replaced before its turn is never serialised).
    std::shared_ptr<const google::protobuf::Message> message;
    bool coalescable = false;  // see Coalesced()
    bool in_progress = false;  // the writer has it (its content is fixed)
    // When set and `path` exists: link `path` to it before replacing `path`.
    std::string keep_previous;
    // Runs on the writer once `path` is down.
    std::function<void()> after;
    // An append to the result log `path` (see AppendResult): the records
    // (seq, serialized UnitResult, learner_version) framed by the writer,
    // each one's
    // `durable`, and where the batch starts in the file (-1 before the
    // first attempt; a retry cuts what a failed one left from there).
    bool append = false;
    struct Record {
      int64_t seq;
      std::string bytes;
      int64_t learner_version;
    };
    std::vector<Record> records;
    std::vector<std::function<void(absl::Status)>> durable;
    int64_t append_offset = -1;
  };
  void QueueWrite(std::string key, std::string path, std::string data,
                  std::string keep_previous = "",
                  std::function<void()> after = nullptr);
  // A write of `message`, sealed by the writer; `coalescable`: a later one
  // of the same path may replace it before its turn (then the replaced one
  // keeps its `keep_previous` and `after`).
  void QueueSealed(std::string key, std::string path,
                   std::shared_ptr<const google::protobuf::Message> message,
                   std::string keep_previous = "",
                   std::function<void()> after = nullptr,
                   bool coalescable = true);
  // AppendResult's queueing: joins the job's pending append or queues one.
  void QueueAppend(const std::string& id, int64_t seq, std::string result_bytes,
                   int64_t learner_version,
                   std::function<void(absl::Status)> durable)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Gives `w` the next ticket and queues it.
  void Enqueue(Write w) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // The first write whose key has no earlier pending write and is not
  // waiting for its retry time; null if none (`*wake`: the earliest retry).
  Write* NextWrite(absl::Time now, absl::Time* wake)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // `w` is the writer's (in_progress): an append records its offset in it.
  static absl::Status DoWrite(Write& w);
  void WriteLoop();

  const std::string data_dir_;
  const RetryPolicy retry_;
  Clock* const clock_;
  absl::Mutex mu_;
  absl::CondVar write_cv_;  // a write was queued, done, failed, or shutdown
  bool shutdown_ ABSL_GUARDED_BY(mu_) = false;
  bool writer_running_ ABSL_GUARDED_BY(mu_) = false;
  // Pending writes in queue order; the writer removes a write once it is
  // down (or dropped at shutdown), so writes_.front() is the oldest pending.
  std::deque<Write> writes_ ABSL_GUARDED_BY(mu_);
  int64_t writes_queued_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t coalesced_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t log_appends_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t log_records_ ABSL_GUARDED_BY(mu_) = 0;
  // Job id -> the first seq of the segment its next result goes to.
  std::map<std::string, int64_t> log_segment_ ABSL_GUARDED_BY(mu_);
  struct KeyStall {
    Stall stall;
    absl::Time next_try;
  };
  std::map<std::string, KeyStall> stalls_ ABSL_GUARDED_BY(mu_);
  std::thread writer_;
};

}  // namespace scoe

#endif  // SCOE_SERVER_JOB_STORE_H_
