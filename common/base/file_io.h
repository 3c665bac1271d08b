// The one module for files and directories: whole-file reads, the atomic
// write every persisted file goes through, directory creation and listing.
// Errors name the path. Stateless; safe from any thread.
#ifndef SCOE_COMMON_BASE_FILE_IO_H_
#define SCOE_COMMON_BASE_FILE_IO_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace scoe {

absl::StatusOr<std::string> ReadFile(const std::string& path);
// Writes to `path.tmp`, fsyncs, renames over `path`: a reader sees the old or
// the new file, never a torn one. (Test hook: SCOE_TEST_CRASH_AT_WRITE=N in
// the environment kills the process in the middle of its Nth write; see
// file_io.cc.)
absl::Status WriteFileAtomic(const std::string& path, absl::string_view data);
// mkdir -p: creates `path` and any missing parents; an existing directory is
// fine. PermissionDenied naming the path otherwise.
absl::Status MakeDirs(const std::string& path);
// The names in directory `path` (not "." or ".."), sorted; empty when it
// cannot be read.
std::vector<std::string> ListDir(const std::string& path);

}  // namespace scoe

#endif  // SCOE_COMMON_BASE_FILE_IO_H_
