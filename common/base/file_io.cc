#include "common/base/file_io.h"

#include <dirent.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace scoe {
namespace {

// TEST HOOK (tests/deploy/chaos_test.py), off unless the environment sets
// SCOE_TEST_CRASH_AT_WRITE=N (N >= 1): the Nth WriteFileAtomic of this
// process writes the first half of its data to the temporary file and then
// SIGKILLs its own process, leaving what a process killed in the middle of
// a write leaves: a torn `.tmp` and the old file in place.
void MaybeCrashMidWrite(int fd, const std::string& tmp,
                        absl::string_view data) {
  // Read at every write (a getenv beside an fsync costs nothing); only the
  // writes made while it is set are counted.
  const char* v = std::getenv("SCOE_TEST_CRASH_AT_WRITE");
  int64_t crash_at = 0;
  if (v == nullptr || !absl::SimpleAtoi(v, &crash_at) || crash_at <= 0) return;
  static std::atomic<int64_t> writes{0};
  if (writes.fetch_add(1) + 1 != crash_at) return;
  std::fprintf(stderr,
               "test hook SCOE_TEST_CRASH_AT_WRITE=%lld: killed in the middle "
               "of writing '%s'\n",
               static_cast<long long>(crash_at), tmp.c_str());
  if (::write(fd, data.data(), data.size() / 2) < 0) {
    // Torn or empty: the crash is the point either way.
  }
  ::kill(::getpid(), SIGKILL);
}

}  // namespace

absl::StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return absl::NotFoundError(
        absl::StrCat("cannot open '", path, "': ", std::strerror(errno)));
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad())
    return absl::DataLossError(absl::StrCat("cannot read '", path, "'"));
  return ss.str();
}

absl::Status WriteFileAtomic(const std::string& path, absl::string_view data) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot create '", tmp, "': ", std::strerror(errno)));
  }
  MaybeCrashMidWrite(fd, tmp, data);
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string err = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      return absl::DataLossError(
          absl::StrCat("cannot write '", tmp, "': ", err));
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmp.c_str());
    return absl::DataLossError(absl::StrCat("cannot sync '", tmp, "'"));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    return absl::DataLossError(absl::StrCat("cannot rename '", tmp, "' to '",
                                            path, "': ", std::strerror(errno)));
  }
  return absl::OkStatus();
}

absl::Status MakeDirs(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot create '", path, "': ", ec.message()));
  }
  return absl::OkStatus();
}

std::vector<std::string> ListDir(const std::string& path) {
  std::vector<std::string> names;
  DIR* d = ::opendir(path.c_str());
  if (d == nullptr) return names;
  while (dirent* e = ::readdir(d)) {
    std::string n = e->d_name;
    if (n != "." && n != "..") names.push_back(n);
  }
  ::closedir(d);
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace scoe
