// Runs the built binaries ($SCOE_BIN_DIR/client/scoe and the others) as child
// processes for the end-to-end CLI tests: their stdout, stderr and exit code.
#ifndef SCOE_TESTS_TESTING_CLI_RUN_H_
#define SCOE_TESTS_TESTING_CLI_RUN_H_

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"

namespace scoe::cli_test {

struct Result {
  std::string out, err;
  int code = -1;
};

inline std::string Binary() {
  const char* dir = std::getenv("SCOE_BIN_DIR");
  return absl::StrCat(dir != nullptr ? dir : ".", "/client/scoe");
}

inline std::string TempPath(const std::string& name) {
  const char* tmp = std::getenv("TEST_TMPDIR");
  return absl::StrCat(tmp != nullptr ? tmp : "/tmp", "/scoe_cli_test_",
                      getpid(), "_", name);
}

inline std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// fork + exec of $SCOE_BIN_DIR/`binary` (e.g. "client/scoe") with `args`;
// stdout and stderr go to files.
inline Result RunBinary(const std::string& binary,
                        const std::vector<std::string>& args) {
  const std::string out_path = TempPath("stdout"),
                    err_path = TempPath("stderr");
  const char* dir = std::getenv("SCOE_BIN_DIR");
  const std::string bin = absl::StrCat(dir != nullptr ? dir : ".", "/", binary);
  const pid_t pid = fork();
  if (pid == 0) {
    const int out =
        ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err =
        ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(out, 1);
    dup2(err, 2);
    std::vector<char*> argv = {const_cast<char*>(bin.c_str())};
    for (const std::string& a : args)
      argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(bin.c_str(), argv.data());
    _exit(127);
  }
  Result r;
  int status = 0;
  waitpid(pid, &status, 0);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = Slurp(out_path);
  r.err = Slurp(err_path);
  unlink(out_path.c_str());
  unlink(err_path.c_str());
  return r;
}

inline Result RunScoe(const std::vector<std::string>& args) {
  return RunBinary("client/scoe", args);
}

inline void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

}  // namespace scoe::cli_test

#endif  // SCOE_TESTS_TESTING_CLI_RUN_H_
