// See job_store.h.
#include "server/job_store.h"

#include <unistd.h>

#include <utility>

#include "absl/strings/str_cat.h"
#include "common/base/file_io.h"
#include "common/base/log.h"
#include "common/base/text_proto.h"

namespace scoe {
namespace {

std::string LearnerPath(const std::string& dir, int64_t version) {
  return absl::StrCat(dir, "/learner-", version, ".pb");
}

}  // namespace

JobStore::JobStore(std::string data_dir) : data_dir_(std::move(data_dir)) {}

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
  return ReadBinaryProto(JobDir(id) + "/meta.pb", meta);
}

absl::Status JobStore::ReadCheckpoint(const std::string& id,
                                      JobCheckpoint* cp) const {
  const std::string dir = JobDir(id);
  if (auto s = ReadBinaryProto(dir + "/checkpoint.pb", cp); !s.ok()) return s;
  return ReadBinaryProto(LearnerPath(dir, cp->model_version()),
                         cp->mutable_learner());
}

absl::Status JobStore::ReadCheckpointOnly(const std::string& id,
                                          JobCheckpoint* cp) const {
  return ReadBinaryProto(JobDir(id) + "/checkpoint.pb", cp);
}

absl::Status JobStore::ReadSweep(const std::string& path,
                                 SweepRecord* rec) const {
  return ReadBinaryProto(path, rec);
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
  QueueWrite(JobDir(id) + "/meta.pb", meta.SerializeAsString());
}

void JobStore::SaveSpec(const std::string& id, const JobSpec& spec) {
  QueueWrite(JobDir(id) + "/spec.textproto", ToTextProto(spec));
}

int64_t JobStore::SaveCheckpoint(const std::string& id, JobCheckpoint cp,
                                 int64_t learner_saved) {
  const std::string dir = JobDir(id);
  const bool new_learner = cp.model_version() != learner_saved;
  if (new_learner) {
    QueueWrite(LearnerPath(dir, cp.model_version()),
               cp.learner().SerializeAsString());
  }
  cp.clear_learner();
  QueueWrite(
      dir + "/checkpoint.pb", cp.SerializeAsString(),
      new_learner && learner_saved >= 0 ? LearnerPath(dir, learner_saved) : "");
  return cp.model_version();
}

void JobStore::SaveSweep(const SweepRecord& rec) {
  QueueWrite(absl::StrCat(data_dir_, "/sweeps/", rec.sweep_id(), ".pb"),
             rec.SerializeAsString());
}

void JobStore::ForgetRun(const std::string& id) const {
  const std::string dir = JobDir(id);
  for (const std::string& name : ListDir(dir)) {
    if (name == "checkpoint.pb" || name.rfind("learner-", 0) == 0) {
      ::unlink((dir + "/" + name).c_str());
    }
  }
}

int64_t JobStore::WriteTicket() {
  absl::MutexLock lock(&mu_);
  return writes_queued_;
}

void JobStore::WaitForWrites(int64_t ticket) {
  absl::MutexLock lock(&mu_);
  while (writes_done_ < ticket && writer_running_) write_cv_.Wait(&mu_);
}

void JobStore::QueueWrite(std::string path, std::string data,
                          std::string unlink_after) {
  absl::MutexLock lock(&mu_);
  writes_.push_back(
      Write{std::move(path), std::move(data), std::move(unlink_after)});
  ++writes_queued_;
  write_cv_.SignalAll();
}

void JobStore::WriteLoop() {
  absl::MutexLock lock(&mu_);
  while (true) {
    while (writes_.empty() && !shutdown_) write_cv_.Wait(&mu_);
    if (writes_.empty()) break;  // shut down and drained
    Write w = std::move(writes_.front());
    writes_.pop_front();
    mu_.Unlock();
    absl::Status s = WriteFileAtomic(w.path, w.data);
    if (!s.ok()) Log("scoe-server", "write failed: %s", s.ToString());
    if (s.ok() && !w.unlink_after.empty()) ::unlink(w.unlink_after.c_str());
    mu_.Lock();
    ++writes_done_;
    write_cv_.SignalAll();
  }
  writer_running_ = false;
  write_cv_.SignalAll();
}

}  // namespace scoe
