// File IO and textproto parsing shared by every config and data file. Errors
// name the file and, for parse errors, the line and column.
#ifndef SCOE_COMMON_DOMAIN_TEXT_PROTO_H_
#define SCOE_COMMON_DOMAIN_TEXT_PROTO_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "google/protobuf/message.h"

namespace scoe {

absl::StatusOr<std::string> ReadFile(const std::string& path);
// Writes to `path.tmp`, fsyncs, renames over `path`: a reader sees the old or
// the new file, never a torn one.
absl::Status WriteFileAtomic(const std::string& path, absl::string_view data);

absl::Status ParseTextProto(absl::string_view text,
                            absl::string_view source_name,
                            google::protobuf::Message* message);
std::string ToTextProto(const google::protobuf::Message& message);
// ReadFile + ParseTextProto, errors naming the file.
absl::Status ReadTextProto(const std::string& path,
                           google::protobuf::Message* message);

absl::Status ReadBinaryProto(const std::string& path,
                             google::protobuf::Message* message);
absl::Status WriteBinaryProto(const std::string& path,
                              const google::protobuf::Message& message);

}  // namespace scoe

#endif  // SCOE_COMMON_DOMAIN_TEXT_PROTO_H_
