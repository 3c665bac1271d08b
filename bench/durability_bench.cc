// What durability costs per checkpoint (docs/distributed.md, "Durability"):
// a checkpoint of the real size (a ~3.5 MB learner file plus the small
// checkpoint.pb) written on the filesystem of --dir (put it on the data
// directory's filesystem), three ways, interleaved, --repeats times each:
//   baseline   temp file, fsync, rename: WriteFileAtomic as it was, without
//              the directory's fsync (re-implemented here, as the baseline)
//   dir-sync   WriteFileAtomic: the same plus the directory's fsync
//   store      JobStore::SaveCheckpoint through the writer thread, waited
//              for: sealing (length + SHA-256 digest), the learner file, the
//              hard link to checkpoint.prev.pb, checkpoint.pb, each with its
//              directory fsync, and the old learner file's removal
// and, to tell the costs apart, `seal`: sealing the two files in memory
// alone (no I/O). Prints the median milliseconds of each and its ratio to the
// baseline.
//
// Usage: durability_bench [--dir DIR] [--repeats R] [--mb MB]
#include <fcntl.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/base/file_io.h"
#include "proto/job.pb.h"
#include "server/job_store.h"
#include "server/sealed_file.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

// The write without the directory's fsync.
bool WriteNoDirSync(const std::string& path, const std::string& data) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return false;
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0) {
      ::close(fd);
      return false;
    }
    done += static_cast<size_t>(n);
  }
  const bool ok = ::fsync(fd) == 0;
  return ::close(fd) == 0 && ok && ::rename(tmp.c_str(), path.c_str()) == 0;
}

// CPU time of the process so far, in milliseconds.
double CpuMs() {
  timespec ts;
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

int Main(int argc, char** argv) {
  std::string base;
  int repeats = 21;
  double mb = 3.5;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--dir") {
      base = argv[i + 1];
    } else if (flag == "--repeats" && absl::SimpleAtoi(argv[i + 1], &repeats) &&
               repeats >= 1) {
    } else if (flag == "--mb" && absl::SimpleAtod(argv[i + 1], &mb) && mb > 0) {
    } else {
      std::fprintf(stderr,
                   "durability_bench: bad flag %s %s (--dir DIR, --repeats "
                   ">= 1, --mb > 0)\n",
                   argv[i], argv[i + 1]);
      return 2;
    }
  }
  TempDir tmp("scoe-durability-bench-", base);
  if (!tmp.ok()) {
    std::fprintf(stderr, "durability_bench: %s\n", tmp.error().c_str());
    return 1;
  }
  // A learner state of the real size (weights stand in for the replay
  // buffer: the cost depends on the bytes, not on what they mean).
  JobCheckpoint cp;
  cp.set_model_version(1);
  cp.set_episodes(1000);
  const int floats = static_cast<int>(mb * 1e6 / 4);
  auto* online = cp.mutable_learner()->mutable_online();
  online->Reserve(floats);
  uint32_t x = 12345;
  for (int i = 0; i < floats; ++i) {
    x = x * 1664525u + 1013904223u;
    online->Add(static_cast<float>(x >> 8) / (1 << 24));
  }
  const std::string learner = cp.learner().SerializeAsString();
  JobCheckpoint small = cp;
  small.clear_learner();
  const std::string checkpoint = small.SerializeAsString();
  const std::string dir = tmp.path();

  JobStore store(dir + "/data");
  if (auto s = store.Open(); !s.ok() || !store.MakeJobDir("j1").ok()) {
    std::fprintf(stderr, "durability_bench: %s\n", s.ToString().c_str());
    return 1;
  }
  store.StartWriter();
  std::vector<double> t_base, t_sync, t_store, t_seal;
  std::vector<double> c_base, c_sync, c_store, c_seal;
  int64_t version = 0;
  for (int r = 0; r < repeats; ++r) {
    const double u0 = CpuMs();
    absl::Time t0 = absl::Now();
    if (!WriteNoDirSync(dir + "/learner-b.pb", learner) ||
        !WriteNoDirSync(dir + "/checkpoint-b.pb", checkpoint)) {
      std::fprintf(stderr, "durability_bench: baseline write failed\n");
      return 1;
    }
    absl::Time t1 = absl::Now();
    const double u1 = CpuMs();
    if (!WriteFileAtomic(dir + "/learner-s.pb", learner).ok() ||
        !WriteFileAtomic(dir + "/checkpoint-s.pb", checkpoint).ok()) {
      std::fprintf(stderr, "durability_bench: dir-sync write failed\n");
      return 1;
    }
    absl::Time t2 = absl::Now();
    const double u2 = CpuMs();
    cp.set_model_version(++version);
    store.SaveCheckpoint("j1", cp, version - 1 > 0 ? version - 1 : -1);
    if (auto s = store.WaitForWrites(store.WriteTicket()); !s.ok()) {
      std::fprintf(stderr, "durability_bench: %s\n", s.ToString().c_str());
      return 1;
    }
    absl::Time t3 = absl::Now();
    const double u3 = CpuMs();
    const size_t sealed =
        SealMessage(cp.learner()).size() + SealMessage(small).size();
    absl::Time t4 = absl::Now();
    const double u4 = CpuMs();
    c_base.push_back(u1 - u0);
    c_sync.push_back(u2 - u1);
    c_store.push_back(u3 - u2);
    c_seal.push_back(u4 - u3);
    if (sealed < learner.size()) return 1;
    t_seal.push_back(absl::ToDoubleMilliseconds(t4 - t3));
    t_base.push_back(absl::ToDoubleMilliseconds(t1 - t0));
    t_sync.push_back(absl::ToDoubleMilliseconds(t2 - t1));
    t_store.push_back(absl::ToDoubleMilliseconds(t3 - t2));
  }
  const double b = Median(t_base), s = Median(t_sync), st = Median(t_store),
               se = Median(t_seal);
  std::printf(
      "checkpoint of %.2f MB learner + %zu B checkpoint on %s, %d repeats "
      "(medians)\n",
      learner.size() / 1e6, checkpoint.size(), dir.c_str(), repeats);
  std::printf("%-10s %10s %8s %10s\n", "write", "wall ms", "ratio", "cpu ms");
  std::printf("%-10s %10.2f %8.2f %10.2f\n", "baseline", b, 1.0,
              Median(c_base));
  std::printf("%-10s %10.2f %8.2f %10.2f\n", "dir-sync", s, s / b,
              Median(c_sync));
  std::printf("%-10s %10.2f %8.2f %10.2f\n", "store", st, st / b,
              Median(c_store));
  std::printf("%-10s %10.2f %8.2f %10.2f\n", "seal", se, se / b,
              Median(c_seal));
  return 0;
}

}  // namespace
}  // namespace scoe

int main(int argc, char** argv) { return scoe::Main(argc, argv); }
