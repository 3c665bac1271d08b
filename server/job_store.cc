// See job_store.h.
#include "server/job_store.h"

#include <unistd.h>

#include <algorithm>
#include <limits>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/base/file_io.h"
#include "common/base/log.h"
#include "common/base/text_proto.h"
#include "server/result_log.h"
#include "server/sealed_file.h"

namespace scoe {
namespace {

std::string LearnerPath(const std::string& dir, int64_t version) {
  return absl::StrCat(dir, "/learner-", version, ".pb");
}

// Removes the learner-<v>.pb files of `dir` whose v is older than `a` and
// not `b` (the newer ones belong to training results logged after the
// checkpoint that names `a`).
void RemoveLearnersBut(const std::string& dir, int64_t a, int64_t b) {
  for (const std::string& name : ListDir(dir)) {
    int64_t v;
    if (name.rfind("learner-", 0) != 0 || name.size() < 12 ||
        name.substr(name.size() - 3) != ".pb" ||
        !absl::SimpleAtoi(name.substr(8, name.size() - 11), &v)) {
      continue;
    }
    if (v < a && v != b) ::unlink((dir + "/" + name).c_str());
  }
}

// Removes the result log segments of `dir` that start before `next_seq`
// (every record in them is older than the checkpoint just written).
void RemoveLogsBefore(const std::string& dir, int64_t next_seq) {
  for (const std::string& name : ResultLogSegments(dir)) {
    if (ResultLogFirstSeq(name) < next_seq)
      ::unlink((dir + "/" + name).c_str());
  }
}

// One checkpoint file with the learner state it names.
absl::Status ReadOneCheckpoint(const std::string& dir, const std::string& path,
                               JobCheckpoint* cp) {
  cp->Clear();
  if (auto s = ReadSealedProto(path, cp); !s.ok()) return s;
  return ReadSealedProto(LearnerPath(dir, cp->model_version()),
                         cp->mutable_learner());
}

}  // namespace

JobStore::JobStore(std::string data_dir, RetryPolicy retry, Clock* clock)
    : data_dir_(std::move(data_dir)), retry_(retry), clock_(clock) {}

JobStore::~JobStore() {
  Shutdown();
  Join();
}

absl::Status JobStore::Open() {
  if (data_dir_.empty())
    return absl::InvalidArgumentError("--data-dir is required");
  if (auto s = MakeDirs(data_dir_); !s.ok()) return s;
  if (auto s = MakeDirs(data_dir_ + "/jobs"); !s.ok()) return s;
  return MakeDirs(data_dir_ + "/sweeps");
}

void JobStore::StartWriter() {
  {
    absl::MutexLock lock(&mu_);
    writer_running_ = true;
  }
  writer_ = std::thread([this]() { WriteLoop(); });
}

void JobStore::Shutdown() {
  absl::MutexLock lock(&mu_);
  shutdown_ = true;
  write_cv_.SignalAll();  // the writer drains what is queued, then exits
}

void JobStore::Join() {
  if (writer_.joinable()) writer_.join();
}

std::vector<std::string> JobStore::JobIds() const {
  return ListDir(data_dir_ + "/jobs");
}

std::vector<std::string> JobStore::SweepPaths() const {
  std::vector<std::string> paths;
  for (const std::string& name : ListDir(data_dir_ + "/sweeps")) {
    if (name.size() < 4 || name.substr(name.size() - 3) != ".pb") continue;
    paths.push_back(data_dir_ + "/sweeps/" + name);
  }
  return paths;
}

std::string JobStore::JobDir(const std::string& id) const {
  return absl::StrCat(data_dir_, "/jobs/", id);
}

std::string JobStore::ResultsDir(const std::string& id) const {
  return JobDir(id) + "/results";
}

absl::Status JobStore::MakeJobDir(const std::string& id) const {
  return MakeDirs(JobDir(id));
}

absl::Status JobStore::ReadMeta(const std::string& id,
                                v1::JobMeta* meta) const {
  return ReadSealedProto(JobDir(id) + "/meta.pb", meta);
}

absl::Status JobStore::LoadCheckpoint(const std::string& id, JobCheckpoint* cp,
                                      std::vector<std::string>* damaged) const {
  const std::string dir = JobDir(id);
  const std::string current = dir + "/checkpoint.pb";
  absl::Status s = ReadOneCheckpoint(dir, current, cp);
  if (s.ok()) return s;
  damaged->push_back(std::string(s.message()));
  if (::access(current.c_str(), F_OK) == 0) {
    // Never linked over the good previous one by the next save.
    ::rename(current.c_str(), (current + ".damaged").c_str());
  }
  absl::Status prev = ReadOneCheckpoint(dir, dir + "/checkpoint.prev.pb", cp);
  if (prev.ok()) return prev;
  damaged->push_back(std::string(prev.message()));
  return absl::DataLossError(
      absl::StrCat("no good checkpoint: ", absl::StrJoin(*damaged, "; ")));
}

absl::Status JobStore::ReadCheckpointOnly(const std::string& id,
                                          JobCheckpoint* cp) const {
  const std::string dir = JobDir(id);
  if (ReadSealedProto(dir + "/checkpoint.pb", cp).ok()) return absl::OkStatus();
  cp->Clear();
  return ReadSealedProto(dir + "/checkpoint.prev.pb", cp);
}

absl::Status JobStore::ReadSweep(const std::string& path,
                                 SweepRecord* rec) const {
  return ReadSealedProto(path, rec);
}

absl::StatusOr<v1::FetchResultsResponse> JobStore::ReadResults(
    const std::string& id) const {
  const std::string dir = ResultsDir(id);
  v1::FetchResultsResponse resp;
  for (const std::string& name : ListDir(dir)) {
    if (name.size() > 4 && name.substr(name.size() - 4) == ".tmp") continue;
    auto content = ReadFile(dir + "/" + name);
    if (!content.ok()) return content.status();
    v1::ResultFile* f = resp.add_files();
    f->set_name(name);
    f->set_content(std::move(*content));
  }
  return resp;
}

void JobStore::SaveMeta(const std::string& id, const v1::JobMeta& meta) {
  QueueSealed(id, JobDir(id) + "/meta.pb",
              std::make_shared<const v1::JobMeta>(meta));
}

void JobStore::SaveSpec(const std::string& id, const JobSpec& spec) {
  QueueWrite(id, JobDir(id) + "/spec.textproto", ToTextProto(spec));
}

void JobStore::AppendResult(const std::string& id, int64_t seq,
                            std::string result_bytes, int64_t learner_version,
                            std::function<void(absl::Status)> durable) {
  absl::Status refused;
  {
    absl::MutexLock lock(&mu_);
    if (shutdown_ && !writer_running_) {
      // Nothing would write it.
      refused = absl::UnavailableError(absl::StrCat(
          "job ", id, ": result ", seq, " not logged: the server is stopping"));
    } else if (auto st = stalls_.find(id); st != stalls_.end()) {
      // Queued behind the job's failing write: answered now, not after
      // however long the disk takes to come back; written with the rest.
      refused = absl::DataLossError(absl::StrCat(
          "the result is accepted but not durable: ", st->second.stall.error));
      QueueAppend(id, seq, std::move(result_bytes), learner_version,
                  [](absl::Status) {});
    } else {
      QueueAppend(id, seq, std::move(result_bytes), learner_version,
                  std::move(durable));
      return;
    }
  }
  durable(refused);
}

void JobStore::QueueAppend(const std::string& id, int64_t seq,
                           std::string result_bytes, int64_t learner_version,
                           std::function<void(absl::Status)> durable) {
  auto seg = log_segment_.try_emplace(id, seq).first;
  const std::string path = JobDir(id) + "/" + ResultLogName(seg->second);
  // The newest write of the job, if it is an append to the same segment not
  // yet being written: the record joins its batch.
  for (auto it = writes_.rbegin(); it != writes_.rend(); ++it) {
    if (it->key != id) continue;
    if (it->append && !it->in_progress && it->path == path) {
      it->records.push_back({seq, std::move(result_bytes), learner_version});
      it->durable.push_back(std::move(durable));
      return;
    }
    break;
  }
  Write w;
  w.key = id;
  w.path = path;
  w.append = true;
  w.records.push_back({seq, std::move(result_bytes), learner_version});
  w.durable.push_back(std::move(durable));
  Enqueue(std::move(w));
}

void JobStore::StartResultLog(const std::string& id, int64_t next_seq) {
  absl::MutexLock lock(&mu_);
  log_segment_[id] = next_seq;
}

void JobStore::RemoveResultLog(const std::string& id) const {
  RemoveLogsBefore(JobDir(id), std::numeric_limits<int64_t>::max());
}

int64_t JobStore::LogAppends() {
  absl::MutexLock lock(&mu_);
  return log_appends_;
}

int64_t JobStore::LogRecords() {
  absl::MutexLock lock(&mu_);
  return log_records_;
}

int64_t JobStore::SaveCheckpoint(const std::string& id, JobCheckpoint cp,
                                 int64_t learner_saved,
                                 std::shared_ptr<const LearnerState> learner,
                                 int64_t next_seq, bool learner_on_disk) {
  const std::string dir = JobDir(id);
  {
    absl::MutexLock lock(&mu_);
    log_segment_[id] = next_seq;
  }
  const int64_t version = cp.model_version();
  if (version != learner_saved && !learner_on_disk) {
    if (learner == nullptr) {
      learner = std::make_shared<const LearnerState>(
          std::move(*cp.mutable_learner()));
    }
    // Not coalescable: each version's file is written (the checkpoints
    // after it name it).
    QueueSealed(id, LearnerPath(dir, version), std::move(learner), "", nullptr,
                /*coalescable=*/false);
  }
  cp.clear_learner();
  // checkpoint.prev.pb (after the link) names learner_saved. A checkpoint
  // that replaces this one before its turn names the same version (a new
  // version queues its learner file first, which nothing coalesces across),
  // and the previous checkpoint on disk is still the one that names
  // learner_saved: this `after` stays right for it.
  QueueSealed(id, dir + "/checkpoint.pb",
              std::make_shared<const JobCheckpoint>(std::move(cp)),
              dir + "/checkpoint.prev.pb",
              [dir, version, learner_saved, next_seq]() {
                RemoveLearnersBut(dir, version, learner_saved);
                RemoveLogsBefore(dir, next_seq);
              });
  return version;
}

void JobStore::SaveLearner(const std::string& id, int64_t version,
                           std::shared_ptr<const LearnerState> learner) {
  // Not coalescable: each version's file is written (records name it).
  QueueSealed(id, LearnerPath(JobDir(id), version), std::move(learner), "",
              nullptr, /*coalescable=*/false);
}

absl::Status JobStore::LoadLearner(const std::string& id, int64_t version,
                                   LearnerState* learner) const {
  return ReadSealedProto(LearnerPath(JobDir(id), version), learner);
}

void JobStore::SaveSweep(const SweepRecord& rec) {
  QueueWrite("sweep:" + rec.sweep_id(),
             absl::StrCat(data_dir_, "/sweeps/", rec.sweep_id(), ".pb"),
             SealMessage(rec));
}

void JobStore::ForgetRun(const std::string& id) const {
  const std::string dir = JobDir(id);
  for (const std::string& name : ListDir(dir)) {
    if (name.rfind("checkpoint.", 0) == 0 || name.rfind("learner-", 0) == 0 ||
        ResultLogFirstSeq(name) >= 0) {
      ::unlink((dir + "/" + name).c_str());
    }
  }
}

int64_t JobStore::WriteTicket() {
  absl::MutexLock lock(&mu_);
  return writes_queued_;
}

absl::Status JobStore::WaitForWrites(int64_t ticket) {
  absl::MutexLock lock(&mu_);
  while (writer_running_ && !writes_.empty() && writes_.front().seq <= ticket) {
    for (const Write& w : writes_) {
      if (w.seq > ticket) break;
      if (auto it = stalls_.find(w.key); it != stalls_.end())
        return absl::DataLossError(it->second.stall.error);
    }
    write_cv_.Wait(&mu_);
  }
  return absl::OkStatus();
}

std::map<std::string, JobStore::Stall> JobStore::Stalls() {
  absl::MutexLock lock(&mu_);
  std::map<std::string, Stall> out;
  for (const auto& [key, ks] : stalls_) out[key] = ks.stall;
  return out;
}

void JobStore::QueueWrite(std::string key, std::string path, std::string data,
                          std::string keep_previous,
                          std::function<void()> after) {
  Write w;
  w.key = std::move(key);
  w.path = std::move(path);
  w.data = std::move(data);
  w.keep_previous = std::move(keep_previous);
  w.after = std::move(after);
  absl::MutexLock lock(&mu_);
  Enqueue(std::move(w));
}

void JobStore::Enqueue(Write w) {
  w.seq = ++writes_queued_;
  writes_.push_back(std::move(w));
  write_cv_.SignalAll();
}

void JobStore::QueueSealed(
    std::string key, std::string path,
    std::shared_ptr<const google::protobuf::Message> message,
    std::string keep_previous, std::function<void()> after, bool coalescable) {
  absl::MutexLock lock(&mu_);
  // The newest write of this file, if every write of the key after it is
  // coalescable too and none of them (nor it) is being written.
  for (auto it = writes_.rbegin(); coalescable && it != writes_.rend(); ++it) {
    if (it->key != key) continue;
    if (!it->coalescable || it->in_progress) break;
    if (it->path == path) {
      it->message = std::move(message);
      ++coalesced_;
      return;
    }
  }
  Write w;
  w.key = std::move(key);
  w.path = std::move(path);
  w.message = std::move(message);
  w.coalescable = coalescable;
  w.keep_previous = std::move(keep_previous);
  w.after = std::move(after);
  Enqueue(std::move(w));
}

int64_t JobStore::Coalesced() {
  absl::MutexLock lock(&mu_);
  return coalesced_;
}

JobStore::Write* JobStore::NextWrite(absl::Time now, absl::Time* wake) {
  // Keys with an earlier write still pending (or waiting for its retry).
  std::vector<const std::string*> blocked;
  for (Write& w : writes_) {
    if (std::any_of(blocked.begin(), blocked.end(),
                    [&](const std::string* k) { return *k == w.key; })) {
      continue;
    }
    auto it = stalls_.find(w.key);
    if (it != stalls_.end() && !shutdown_ && it->second.next_try > now) {
      *wake = std::min(*wake, it->second.next_try);
      blocked.push_back(&w.key);
      continue;
    }
    return &w;
  }
  return nullptr;
}

absl::Status JobStore::DoWrite(Write& w) {
  if (w.append) {
    std::string data;
    size_t size = 0;
    for (const Write::Record& r : w.records) size += r.bytes.size() + 48;
    data.reserve(size);  // framed in place: one copy of each result
    for (const Write::Record& r : w.records)
      AppendResultRecord(r.seq, r.bytes, r.learner_version, &data);
    return AppendFileDurable(w.path, &w.append_offset, data);
  }
  if (!w.keep_previous.empty() && ::access(w.path.c_str(), F_OK) == 0) {
    if (auto s = LinkOver(w.path, w.keep_previous); !s.ok()) return s;
  }
  if (auto s = WriteFileAtomic(
          w.path, w.message != nullptr ? SealMessage(*w.message) : w.data);
      !s.ok()) {
    return s;
  }
  if (w.after) w.after();
  return absl::OkStatus();
}

void JobStore::WriteLoop() {
  absl::MutexLock lock(&mu_);
  while (true) {
    if (writes_.empty() && shutdown_) break;  // shut down and drained
    absl::Time wake = absl::InfiniteFuture();
    Write* w = NextWrite(clock_->Now(), &wake);
    if (w == nullptr) {
      clock_->WaitWithDeadline(&mu_, &write_cv_, wake);
      continue;
    }
    // Elements of a deque stay where they are while others are pushed at
    // the back, and only this thread removes any: `*w` stays valid, and
    // in_progress keeps QueueSealed from changing its content meanwhile.
    w->in_progress = true;
    mu_.Unlock();
    const absl::Status s = DoWrite(*w);
    mu_.Lock();
    w->in_progress = false;
    const int64_t seq = w->seq;
    const std::string key = w->key;
    const absl::Time now = clock_->Now();
    // The appended records' callbacks, run below with mu_ released: OK once
    // they are down, else the first failure's error (answered once; the
    // batch is still retried).
    std::vector<std::function<void(absl::Status)>> notify =
        std::move(w->durable);
    w->durable.clear();
    if (s.ok() && w->append) {
      ++log_appends_;
      log_records_ += static_cast<int64_t>(w->records.size());
    }
    if (s.ok()) {
      if (auto it = stalls_.find(key); it != stalls_.end()) {
        Log("scoe-server", "%s: '%s' written after %d failed attempts (%.1f s)",
            key, w->path, it->second.stall.attempts,
            absl::ToDoubleSeconds(now - it->second.stall.since));
        stalls_.erase(it);
      }
      writes_.erase(
          std::find_if(writes_.begin(), writes_.end(),
                       [seq](const Write& x) { return x.seq == seq; }));
    } else {
      KeyStall& ks = stalls_[key];
      // Every record queued behind the failed write waits for it too: they
      // are answered now, with its error (and written after it).
      for (Write& x : writes_) {
        if (x.key != key) continue;
        for (auto& d : x.durable) notify.push_back(std::move(d));
        x.durable.clear();
      }
      if (ks.stall.attempts == 0) {
        ks.stall.file = w->path;
        ks.stall.since = now;
        Log("scoe-server",
            "write failed: %s: %s: stalled, retrying in %s (no units of it "
            "are leased meanwhile)",
            key, s.ToString(), absl::FormatDuration(retry_.DelayAfter(1)));
      }
      ++ks.stall.attempts;
      ks.stall.error = std::string(s.message());
      ks.next_try = now + retry_.DelayAfter(ks.stall.attempts);
      if (shutdown_) {
        // The last try failed: this key's pending writes are lost, in order
        // (none of them may land without the ones before it).
        for (auto it = writes_.begin(); it != writes_.end();) {
          if (it->key != key) {
            ++it;
            continue;
          }
          Log("scoe-server", "%s: '%s' not written at shutdown: %s", key,
              it->path, ks.stall.error);
          for (auto& d : it->durable) notify.push_back(std::move(d));
          it = writes_.erase(it);
        }
        stalls_.erase(key);
      }
    }
    write_cv_.SignalAll();
    if (!notify.empty()) {
      mu_.Unlock();
      for (auto& d : notify) {
        d(s.ok()
              ? s
              : absl::DataLossError(absl::StrCat(
                    "the result is accepted but not durable: ", s.message())));
      }
      mu_.Lock();
    }
  }
  writer_running_ = false;
  write_cv_.SignalAll();
}

}  // namespace scoe
