// A size-limited tmpfs mounted on a fresh temporary directory, for the tests
// of a full disk: writes beyond its size fail with ENOSPC, and Resize grows
// (or shrinks) it in place (a remount keeps the files). Unmounted (and the
// directory removed) when the SmallFs is destroyed. Mounting needs root
// (CAP_SYS_ADMIN); without it ok() is false and why() says so, for a
// GTEST_SKIP. No GoogleTest here.
//
//   SmallFs fs(1 << 20);
//   if (!fs.ok()) GTEST_SKIP() << fs.why();
//   ... fs.path() ...; fs.Resize(8 << 20);
#ifndef SCOE_TESTS_TESTING_SMALL_FS_H_
#define SCOE_TESTS_TESTING_SMALL_FS_H_

#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>

#include "tests/testing/temp_dir.h"

namespace scoe {

class SmallFs {
 public:
  explicit SmallFs(int64_t bytes) {
    if (!dir_.ok()) {
      why_ = dir_.error();
      return;
    }
    if (::geteuid() != 0) {
      why_ =
          "mounting a tmpfs needs root (the disk-full tests run as root "
          "in CI)";
      return;
    }
    if (::mount("tmpfs", dir_.path().c_str(), "tmpfs", 0,
                Options(bytes).c_str()) != 0) {
      why_ = std::string("cannot mount a tmpfs on ") + dir_.path() + ": " +
             std::strerror(errno);
      return;
    }
    mounted_ = true;
  }
  ~SmallFs() { Unmount(); }
  SmallFs(const SmallFs&) = delete;
  SmallFs& operator=(const SmallFs&) = delete;

  bool ok() const { return mounted_; }
  const std::string& why() const { return why_; }
  const std::string& path() const { return dir_.path(); }
  // False (with why()) if the remount failed.
  bool Resize(int64_t bytes) {
    if (::mount("tmpfs", dir_.path().c_str(), "tmpfs", MS_REMOUNT,
                Options(bytes).c_str()) != 0) {
      why_ = std::string("cannot resize the tmpfs: ") + std::strerror(errno);
      return false;
    }
    return true;
  }
  void Unmount() {
    if (mounted_ && ::umount2(dir_.path().c_str(), MNT_DETACH) == 0)
      mounted_ = false;
  }

 private:
  static std::string Options(int64_t bytes) {
    return "size=" + std::to_string(bytes) + ",mode=0755";
  }
  TempDir dir_{"scoe-small-fs-"};
  bool mounted_ = false;
  std::string why_;
};

}  // namespace scoe

#endif  // SCOE_TESTS_TESTING_SMALL_FS_H_
