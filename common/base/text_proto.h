// Protobuf files: textproto parsing and printing, binary proto files, for
// every config and data file. Errors name the file and, for parse errors, the
// line and column. File access goes through file_io.h (included here, since
// every user of one needs the other).
#ifndef SCOE_COMMON_BASE_TEXT_PROTO_H_
#define SCOE_COMMON_BASE_TEXT_PROTO_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/base/file_io.h"
#include "google/protobuf/message.h"

namespace scoe {

absl::Status ParseTextProto(absl::string_view text,
                            absl::string_view source_name,
                            google::protobuf::Message* message);
std::string ToTextProto(const google::protobuf::Message& message);
// The binary encoding with map entries in key order: the same bytes for equal
// messages in every run (for names and cache keys made from a message).
std::string DeterministicBytes(const google::protobuf::Message& message);
// ReadFile + ParseTextProto, errors naming the file.
absl::Status ReadTextProto(const std::string& path,
                           google::protobuf::Message* message);

absl::Status ReadBinaryProto(const std::string& path,
                             google::protobuf::Message* message);
absl::Status WriteBinaryProto(const std::string& path,
                              const google::protobuf::Message& message);

}  // namespace scoe

#endif  // SCOE_COMMON_BASE_TEXT_PROTO_H_
