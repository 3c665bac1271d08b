// Starting a program as a child process with its output in a log file, for
// the multi-process tests and the end-to-end benches. gtest-free; the caller
// owns the pid (waits for it or kills it).
#ifndef SCOE_TESTS_TESTING_SPAWN_H_
#define SCOE_TESTS_TESTING_SPAWN_H_

#include <fcntl.h>
#include <sys/types.h>
#include <unistd.h>

#include <string>
#include <vector>

namespace scoe::testing {

enum class LogMode { kAppend, kTruncate };

// fork + execv of args[0] (a path) with args, stdout and stderr both going
// to `log_path`. Returns the child's pid (-1 if fork failed); a child whose
// exec fails exits 127.
inline pid_t Spawn(const std::vector<std::string>& args,
                   const std::string& log_path,
                   LogMode mode = LogMode::kAppend) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int flags =
        O_WRONLY | O_CREAT | (mode == LogMode::kAppend ? O_APPEND : O_TRUNC);
    const int fd = open(log_path.c_str(), flags, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

}  // namespace scoe::testing

#endif  // SCOE_TESTS_TESTING_SPAWN_H_
