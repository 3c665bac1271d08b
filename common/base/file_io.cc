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
// SCOE_TEST_CRASH_AT_WRITE=N (N >= 1): the Nth write of this process
// (WriteFileAtomic or AppendFileDurable, counted together) writes the first
// half of its data and then SIGKILLs its own process, leaving what a
// process killed in the middle of a write leaves: a torn `.tmp` and the old
// file in place, or a torn tail of the appended file.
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

namespace {

std::string DirOf(const std::string& path) {
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

std::string Errno() { return std::strerror(errno); }

// Writes all of `data` to `fd`; false with errno set on an error.
bool WriteAll(int fd, absl::string_view data) {
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    done += static_cast<size_t>(n);
  }
  return true;
}

}  // namespace

absl::Status SyncDir(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) {
    return absl::DataLossError(
        absl::StrCat("cannot open directory '", path, "': ", Errno()));
  }
  const int rc = ::fsync(fd);
  const std::string err = rc != 0 ? Errno() : "";
  ::close(fd);
  if (rc != 0) {
    return absl::DataLossError(
        absl::StrCat("cannot sync directory '", path, "': ", err));
  }
  return absl::OkStatus();
}

absl::Status WriteFileAtomic(const std::string& path, absl::string_view data) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) {
    const int e = errno;
    const std::string msg =
        absl::StrCat("cannot write '", path, "': cannot create '", tmp,
                     "': ", std::strerror(e));
    return e == EACCES || e == EPERM ? absl::PermissionDeniedError(msg)
                                     : absl::DataLossError(msg);
  }
  // Every failure below removes the temporary: no partial file stays behind
  // (under either name).
  auto fail = [&](absl::string_view what, bool close_fd) {
    const std::string err = Errno();
    if (close_fd) ::close(fd);
    ::unlink(tmp.c_str());
    return absl::DataLossError(
        absl::StrCat("cannot write '", path, "': ", what, ": ", err));
  };
  MaybeCrashMidWrite(fd, tmp, data);
  if (!WriteAll(fd, data)) return fail("write", true);
  if (::fsync(fd) != 0) return fail("fsync", true);
  if (::close(fd) != 0) return fail("close", false);
  if (::rename(tmp.c_str(), path.c_str()) != 0) return fail("rename", false);
  return SyncDir(DirOf(path));
}

absl::Status AppendFileDurable(const std::string& path, int64_t* offset,
                               absl::string_view data) {
  const bool existed = ::access(path.c_str(), F_OK) == 0;
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT, 0644);
  if (fd < 0) {
    const int e = errno;
    const std::string msg = absl::StrCat("cannot append to '", path,
                                         "': cannot open: ", std::strerror(e));
    return e == EACCES || e == EPERM ? absl::PermissionDeniedError(msg)
                                     : absl::DataLossError(msg);
  }
  auto fail = [&](absl::string_view what) {
    const std::string err = Errno();
    ::close(fd);
    return absl::DataLossError(
        absl::StrCat("cannot append to '", path, "': ", what, ": ", err));
  };
  if (*offset < 0) {
    const off_t end = ::lseek(fd, 0, SEEK_END);
    if (end < 0) return fail("lseek");
    *offset = end;
  } else if (::ftruncate(fd, *offset) != 0) {
    // A failed attempt's torn bytes go before the batch is written again.
    return fail("ftruncate");
  }
  if (::lseek(fd, *offset, SEEK_SET) < 0) return fail("lseek");
  MaybeCrashMidWrite(fd, path, data);
  if (!WriteAll(fd, data)) return fail("write");
  if (::fdatasync(fd) != 0) return fail("fdatasync");
  if (::close(fd) != 0) {
    return absl::DataLossError(
        absl::StrCat("cannot append to '", path, "': close: ", Errno()));
  }
  return existed ? absl::OkStatus() : SyncDir(DirOf(path));
}

absl::Status TruncateFile(const std::string& path, int64_t size) {
  if (::truncate(path.c_str(), size) != 0) {
    return absl::DataLossError(absl::StrCat("cannot truncate '", path, "' to ",
                                            size, " bytes: ", Errno()));
  }
  const int fd = ::open(path.c_str(), O_WRONLY);
  if (fd < 0 || ::fsync(fd) != 0) {
    const std::string err = Errno();
    if (fd >= 0) ::close(fd);
    return absl::DataLossError(absl::StrCat("cannot sync '", path, "': ", err));
  }
  ::close(fd);
  return absl::OkStatus();
}

absl::Status LinkOver(const std::string& from, const std::string& to) {
  const std::string tmp = to + ".tmp";
  ::unlink(tmp.c_str());
  if (::link(from.c_str(), tmp.c_str()) != 0) {
    if (errno != EPERM && errno != EXDEV && errno != ENOTSUP) {
      return absl::DataLossError(
          absl::StrCat("cannot link '", from, "' to '", tmp, "': ", Errno()));
    }
    // No hard links here: a copy, through the one writer.
    auto content = ReadFile(from);
    if (!content.ok()) return content.status();
    return WriteFileAtomic(to, *content);
  }
  if (::rename(tmp.c_str(), to.c_str()) != 0) {
    const std::string err = Errno();
    ::unlink(tmp.c_str());
    return absl::DataLossError(
        absl::StrCat("cannot rename '", tmp, "' to '", to, "': ", err));
  }
  return SyncDir(DirOf(to));
}

absl::Status MakeDirs(const std::string& path) {
  // The directories that do not exist yet, outermost first: each one's
  // parent is synced once it is made.
  std::vector<std::string> missing;
  for (std::filesystem::path p(path); !p.empty() && p != p.root_path();
       p = p.parent_path()) {
    std::error_code exists_ec;
    if (std::filesystem::exists(p, exists_ec)) break;
    missing.push_back(p.string());
    if (p.parent_path() == p) break;
  }
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot create '", path, "': ", ec.message()));
  }
  for (auto it = missing.rbegin(); it != missing.rend(); ++it) {
    if (auto s = SyncDir(DirOf(*it)); !s.ok()) return s;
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
