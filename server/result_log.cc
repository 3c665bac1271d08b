// See result_log.h.
#include "server/result_log.h"

#include <algorithm>
#include <cstdio>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/base/content_hash.h"
#include "common/base/file_io.h"
#include "common/base/log.h"
#include "proto/scoe_service.pb.h"

namespace scoe {
namespace {

constexpr char kPrefix[] = "results-";
constexpr char kSuffix[] = ".log";
constexpr size_t kChecksumBytes = 8;
constexpr size_t kHeaderBytes = kChecksumBytes + 4;

void PutVarint(uint64_t v, std::string* out) {
  for (; v >= 0x80; v >>= 7)
    out->push_back(static_cast<char>((v & 0x7f) | 0x80));
  out->push_back(static_cast<char>(v));
}

// The first 8 bytes of the SHA-256 of `data`, as a big-endian number.
uint64_t Checksum(absl::string_view data) {
  uint64_t sum = 0;
  const std::string hex = Sha256Hex(data);
  for (int i = 0; i < 16; ++i) {
    const char c = hex[i];
    sum = sum << 4 | static_cast<uint64_t>(c <= '9' ? c - '0' : c - 'a' + 10);
  }
  return sum;
}

bool AllZero(absl::string_view data) {
  return std::all_of(data.begin(), data.end(), [](char c) { return c == 0; });
}

}  // namespace

std::string ResultLogName(int64_t first_seq) {
  char digits[24];
  std::snprintf(digits, sizeof(digits), "%020lld",
                static_cast<long long>(first_seq));
  return absl::StrCat(kPrefix, digits, kSuffix);
}

int64_t ResultLogFirstSeq(absl::string_view name) {
  const size_t p = sizeof(kPrefix) - 1, s = sizeof(kSuffix) - 1;
  if (name.size() != p + 20 + s || name.substr(0, p) != kPrefix ||
      name.substr(p + 20) != kSuffix) {
    return -1;
  }
  int64_t seq;
  return absl::SimpleAtoi(name.substr(p, 20), &seq) ? seq : -1;
}

std::vector<std::string> ResultLogSegments(const std::string& dir) {
  std::vector<std::string> out;
  // Fixed-width numbers: ListDir's order is seq order.
  for (const std::string& name : ListDir(dir)) {
    if (ResultLogFirstSeq(name) >= 0) out.push_back(name);
  }
  return out;
}

std::string FrameResultRecord(int64_t seq, absl::string_view result_bytes,
                              int64_t learner_version) {
  std::string out;
  out.reserve(kHeaderBytes + 3 * 11 + result_bytes.size());
  AppendResultRecord(seq, result_bytes, learner_version, &out);
  return out;
}

void AppendResultRecord(int64_t seq, absl::string_view result_bytes,
                        int64_t learner_version, std::string* out) {
  // ResultLogRecord{seq = 1, result = 2, learner_version = 3}, fields in
  // number order (the last only when set).
  std::string head;
  head.push_back('\x08');
  PutVarint(static_cast<uint64_t>(seq), &head);
  head.push_back('\x12');
  PutVarint(result_bytes.size(), &head);
  std::string tail;
  if (learner_version != 0) {
    tail.push_back('\x18');
    PutVarint(static_cast<uint64_t>(learner_version), &tail);
  }
  const uint32_t length =
      static_cast<uint32_t>(head.size() + result_bytes.size() + tail.size());
  const size_t start = out->size();
  out->append(kChecksumBytes, '\0');
  for (int i = 0; i < 4; ++i)
    out->push_back(static_cast<char>(length >> (8 * i)));
  out->append(head);
  out->append(result_bytes.data(), result_bytes.size());
  out->append(tail);
  const uint64_t sum =
      Checksum(absl::string_view(*out).substr(start + kChecksumBytes));
  for (int i = 0; i < 8; ++i)
    (*out)[start + i] = static_cast<char>(sum >> (8 * (7 - i)));
}

absl::StatusOr<std::vector<LoggedResult>> ReadResultLog(
    const std::string& dir) {
  std::vector<LoggedResult> out;
  for (const std::string& name : ResultLogSegments(dir)) {
    const std::string path = dir + "/" + name;
    absl::StatusOr<std::string> data = ReadFile(path);
    if (!data.ok()) return data.status();
    const absl::string_view d = *data;
    size_t at = 0;
    while (at < d.size()) {
      const absl::string_view rest = d.substr(at);
      // Why the record at `at` is bad; empty when it is good.
      std::string bad;
      uint32_t length = 0;
      if (rest.size() < kHeaderBytes) {
        bad = absl::StrCat("a record header cut short (", rest.size(), " of ",
                           kHeaderBytes, " bytes)");
      } else {
        for (int i = 0; i < 4; ++i) {
          length |= static_cast<uint32_t>(
                        static_cast<unsigned char>(rest[kChecksumBytes + i]))
                    << (8 * i);
        }
        if (rest.size() - kHeaderBytes < length) {
          bad = absl::StrCat("a record cut short (", rest.size() - kHeaderBytes,
                             " of ", length, " bytes)");
        } else {
          uint64_t want = 0;
          for (size_t i = 0; i < kChecksumBytes; ++i)
            want = want << 8 | static_cast<unsigned char>(rest[i]);
          if (Checksum(rest.substr(kChecksumBytes, 4 + length)) != want) {
            bad = "a record whose checksum does not match";
          }
        }
      }
      if (!bad.empty()) {
        // Where the bad record says it ends: bytes other than zeros after
        // it are records a crash cannot have left unwritten.
        const size_t claimed =
            rest.size() >= kHeaderBytes
                ? std::min(rest.size(), kHeaderBytes + length)
                : rest.size();
        if (!AllZero(rest.substr(claimed))) {
          return absl::DataLossError(absl::StrCat(
              "'", path, "' is damaged at byte ", at, ": ", bad,
              ", with more records after it (acknowledged results would be "
              "lost)"));
        }
        // A torn tail: what an append cut short by a crash leaves.
        Log("scoe-server",
            "result log '%s': torn tail at byte %d (%s, %d bytes): cut at "
            "the last good record",
            path, at, bad, rest.size());
        if (auto s = TruncateFile(path, static_cast<int64_t>(at)); !s.ok())
          return s;
        break;
      }
      v1::ResultLogRecord rec;
      if (!rec.ParseFromArray(rest.data() + kHeaderBytes,
                              static_cast<int>(length))) {
        return absl::DataLossError(
            absl::StrCat("'", path, "' is damaged at byte ", at,
                         ": a record that is not a ResultLogRecord"));
      }
      if (!out.empty() && rec.seq() != out.back().seq + 1) {
        return absl::DataLossError(absl::StrCat(
            "'", path, "' at byte ", at, ": record ", rec.seq(), " follows ",
            out.back().seq, " (records are missing)"));
      }
      LoggedResult& r = out.emplace_back();
      r.seq = rec.seq();
      r.result = std::move(*rec.mutable_result());
      r.learner_version = rec.learner_version();
      r.file = path;
      r.offset = static_cast<int64_t>(at);
      at += kHeaderBytes + length;
    }
  }
  return out;
}

}  // namespace scoe
