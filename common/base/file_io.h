// The one module for files and directories: whole-file reads, the atomic
// write every persisted file goes through, directory creation and listing.
// Errors name the path and carry the OS error. Stateless; safe from any
// thread.
#ifndef SCOE_COMMON_BASE_FILE_IO_H_
#define SCOE_COMMON_BASE_FILE_IO_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace scoe {

absl::StatusOr<std::string> ReadFile(const std::string& path);
// Writes to `path.tmp`, fsyncs it, renames it over `path` and fsyncs the
// directory, so that once it returns OK the new file survives a power loss,
// and a reader sees the old or the new file, never a torn one. On any error
// (open, write, fsync, close, rename, the directory's fsync) the temporary
// file is removed, `path` is left as it was (unless only the directory's
// fsync failed: then `path` may hold either version), and the error names
// `path` and the OS error (e.g. "No space left on device").
// (Test hook: SCOE_TEST_CRASH_AT_WRITE=N in the environment kills the
// process in the middle of its Nth write; see file_io.cc.)
absl::Status WriteFileAtomic(const std::string& path, absl::string_view data);
// Appends `data` to `path` (created if missing, its directory then
// fsynced) at byte `*offset` and fdatasyncs it: once it returns OK the
// bytes survive a power loss. `*offset` < 0: at the end of the file, and
// `*offset` is set to where that was, so that a retry after a failure
// passes it back and first cuts what the failed attempt left (the file is
// truncated to `*offset`). Errors name `path` and the OS error. (The test
// hook of WriteFileAtomic counts these writes too.)
absl::Status AppendFileDurable(const std::string& path, int64_t* offset,
                               absl::string_view data);
// Truncates `path` to `size` bytes and fsyncs it.
absl::Status TruncateFile(const std::string& path, int64_t size);
// Makes `to` a second name of the file `from` (a hard link, atomically
// replacing `to`; a copy where the filesystem has no hard links), then
// fsyncs the directory. Both must be in one directory.
absl::Status LinkOver(const std::string& from, const std::string& to);
// fsyncs directory `path` (so that renames and new entries in it are
// durable).
absl::Status SyncDir(const std::string& path);
// mkdir -p: creates `path` and any missing parents, fsyncing the parent of
// each directory it creates; an existing directory is fine.
// PermissionDenied naming the path otherwise.
absl::Status MakeDirs(const std::string& path);
// The names in directory `path` (not "." or ".."), sorted; empty when it
// cannot be read.
std::vector<std::string> ListDir(const std::string& path);

}  // namespace scoe

#endif  // SCOE_COMMON_BASE_FILE_IO_H_
