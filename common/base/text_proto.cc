#include "common/base/text_proto.h"

#include "absl/strings/str_cat.h"
#include "common/base/file_io.h"
#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/io/tokenizer.h"
#include "google/protobuf/io/zero_copy_stream_impl_lite.h"
#include "google/protobuf/text_format.h"

namespace scoe {
namespace {

class CollectErrors : public google::protobuf::io::ErrorCollector {
 public:
  void AddError(int line, int column, const std::string& message) override {
    if (first_.empty()) {
      first_ = absl::StrCat("line ", line + 1, ", column ", column + 1, ": ",
                            message);
    }
  }
  const std::string& first() const { return first_; }

 private:
  std::string first_;
};

}  // namespace

absl::Status ParseTextProto(absl::string_view text,
                            absl::string_view source_name,
                            google::protobuf::Message* message) {
  google::protobuf::TextFormat::Parser parser;
  CollectErrors errors;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(std::string(text), message)) {
    return absl::InvalidArgumentError(absl::StrCat(
        source_name, ": ",
        errors.first().empty() ? "not a valid textproto" : errors.first()));
  }
  return absl::OkStatus();
}

std::string DeterministicBytes(const google::protobuf::Message& message) {
  std::string out;
  {
    google::protobuf::io::StringOutputStream stream(&out);
    google::protobuf::io::CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    message.SerializeToCodedStream(&coded);
  }
  return out;
}

std::string ToTextProto(const google::protobuf::Message& message) {
  std::string out;
  google::protobuf::TextFormat::PrintToString(message, &out);
  return out;
}

absl::Status ReadTextProto(const std::string& path,
                           google::protobuf::Message* message) {
  auto text = ReadFile(path);
  if (!text.ok()) return text.status();
  return ParseTextProto(*text, path, message);
}

absl::Status ReadBinaryProto(const std::string& path,
                             google::protobuf::Message* message) {
  auto data = ReadFile(path);
  if (!data.ok()) return data.status();
  if (!message->ParseFromString(*data)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "'", path, "' is not a valid ", message->GetTypeName(), " file"));
  }
  return absl::OkStatus();
}

absl::Status WriteBinaryProto(const std::string& path,
                              const google::protobuf::Message& message) {
  std::string data;
  if (!message.SerializeToString(&data)) {
    return absl::InternalError(
        absl::StrCat("cannot serialize ", message.GetTypeName()));
  }
  return WriteFileAtomic(path, data);
}

}  // namespace scoe
