// A job's result log: the write-ahead log of the unit results the job
// accepted, in the order it accepted them, so that a restarted server can
// replay them after the job's last checkpoint (JobCheckpoint.log_seq) and
// end with the bytes of an uninterrupted run. The log is a run of segment
// files jobs/<id>/results-<first seq, 20 digits>.log; a new segment starts
// with each checkpoint, and the older ones are removed once it is durable.
//
// A record on disk: 8 bytes of checksum (the first 8 bytes of the SHA-256
// of the rest of the record, big-endian), 4 bytes of length (of what
// follows, little-endian), then a serialized v1::ResultLogRecord.
//
// Reading: a torn tail (a record cut short or whose checksum fails, with
// nothing but zero bytes, or nothing, after it: what a crash in the middle
// of an append leaves) is cut from the file at the last good record, with a
// log line naming the file and the offset. A bad record with more records
// after it, or a gap in the records' seqs, is corruption of results that
// were acknowledged: an error naming the file and the offset (the job fails
// to restore rather than silently dropping what follows).
//
// Stateless functions; safe from any thread on different directories.
#ifndef SCOE_SERVER_RESULT_LOG_H_
#define SCOE_SERVER_RESULT_LOG_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "proto/job.pb.h"

namespace scoe {

// "results-00000000000000000042.log" for 42.
std::string ResultLogName(int64_t first_seq);
// The segments of `dir` (names), in seq order.
std::vector<std::string> ResultLogSegments(const std::string& dir);
// The first seq a segment name stands for; -1 if `name` is not one.
int64_t ResultLogFirstSeq(absl::string_view name);

// The framed bytes of ResultLogRecord{seq, result, learner_version}, from
// the result's serialized bytes (UnitResult::SerializeAsString), without
// parsing them.
std::string FrameResultRecord(int64_t seq, absl::string_view result_bytes,
                              int64_t learner_version = 0);
// The same appended to `out`, framed in place.
void AppendResultRecord(int64_t seq, absl::string_view result_bytes,
                        int64_t learner_version, std::string* out);

struct LoggedResult {
  int64_t seq = 0;
  UnitResult result;
  // ResultLogRecord.learner_version: > 0 when the result's learner state is
  // in its learner file instead.
  int64_t learner_version = 0;
  std::string file;    // the segment's path
  int64_t offset = 0;  // where the record starts in it
};

// Every record of `dir`'s segments, in order (torn tails cut, see above).
// DataLoss naming the file and the offset for corruption or a gap.
absl::StatusOr<std::vector<LoggedResult>> ReadResultLog(const std::string& dir);

}  // namespace scoe

#endif  // SCOE_SERVER_RESULT_LOG_H_
