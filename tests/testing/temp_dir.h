// A fresh temporary directory, removed with everything in it when the
// TempDir is destroyed. No GoogleTest here, so the benchmarks and the fuzz
// targets use it too.
//
//   TempDir tmp("scoe-sweep-test-");
//   ASSERT_TRUE(tmp.ok()) << tmp.error();
//   WriteFile(tmp.path() + "/x", ...);
#ifndef SCOE_TESTS_TESTING_TEMP_DIR_H_
#define SCOE_TESTS_TESTING_TEMP_DIR_H_

#include <stdlib.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>

namespace scoe {

class TempDir {
 public:
  // Makes `base`/`prefix`XXXXXX (mkdtemp). An empty `base` means $TMPDIR,
  // or /tmp when that is unset or empty.
  explicit TempDir(const std::string& prefix, std::string base = "") {
    if (base.empty()) {
      const char* env = std::getenv("TMPDIR");
      base = env != nullptr && env[0] != '\0' ? env : "/tmp";
    }
    if (base.back() != '/') base += '/';
    std::string tmpl = base + prefix + "XXXXXX";
    if (mkdtemp(tmpl.data()) == nullptr) {
      error_ = "cannot make a temporary directory " + tmpl + ": " +
               std::strerror(errno);
    } else {
      path_ = tmpl;
    }
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir() {
    if (path_.empty() || keep_) return;
    std::error_code ec;  // best effort: a destructor does not throw
    std::filesystem::remove_all(path_, ec);
  }

  // Whether the directory was made; if not, error() says why and path() is
  // empty.
  bool ok() const { return !path_.empty(); }
  const std::string& error() const { return error_; }
  // The directory, without a trailing slash.
  const std::string& path() const { return path_; }
  // Leaves the directory in place when the TempDir is destroyed (to look at
  // a failed test's files).
  void Keep() { keep_ = true; }

 private:
  std::string path_;
  std::string error_;
  bool keep_ = false;
};

}  // namespace scoe

#endif  // SCOE_TESTS_TESTING_TEMP_DIR_H_
