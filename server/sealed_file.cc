// See sealed_file.h.
#include "server/sealed_file.h"

#include <cstdint>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "common/base/content_hash.h"
#include "common/base/file_io.h"
#include "proto/scoe_service.pb.h"

namespace scoe {
namespace {

constexpr uint64_t kSealMagic = 0x53434f4553454131ULL;  // "SCOESEA1"

// A serialized SealedFile starts with the tag of its field 1 (fixed64) and
// the magic, little-endian: fields are serialized in number order.
std::string SealHeader() {
  std::string h(1, '\x09');
  for (int i = 0; i < 8; ++i)
    h.push_back(static_cast<char>((kSealMagic >> (8 * i)) & 0xff));
  return h;
}

}  // namespace

std::string SealMessage(const google::protobuf::Message& message) {
  const size_t size = message.ByteSizeLong();
  v1::SealedFile sealed;
  sealed.set_magic(kSealMagic);
  if (size == 0) {  // proto3 leaves out the empty payload and zero length
    sealed.set_sha256(Sha256Hex(""));
    return sealed.SerializeAsString();
  }
  // The bytes of SealedFile{magic, length, sha256, payload} (fields in
  // number order), with the payload serialised once, in place: a learner
  // state's megabytes are not serialised into a string and then copied into
  // the envelope. The digest is always 64 hex digits, so the head before the
  // payload has the same size before and after it is known.
  sealed.set_length(size);
  auto head = [&sealed, size](const std::string& digest) {
    sealed.set_sha256(digest);
    std::string h = sealed.SerializeAsString();
    h.push_back('\x22');  // field 4, length-delimited
    uint64_t v = size;
    for (; v >= 0x80; v >>= 7)
      h.push_back(static_cast<char>((v & 0x7f) | 0x80));
    h.push_back(static_cast<char>(v));
    return h;
  };
  const size_t head_size = head(std::string(64, '0')).size();
  std::string out(head_size + size, '\0');
  message.SerializeWithCachedSizesToArray(
      reinterpret_cast<uint8_t*>(&out[head_size]));
  const std::string h =
      head(Sha256Hex(absl::string_view(&out[head_size], size)));
  out.replace(0, head_size, h);
  return out;
}

absl::Status UnsealMessage(const std::string& path, absl::string_view data,
                           google::protobuf::Message* message) {
  const std::string type = message->GetTypeName();
  static const std::string* const kHeader = new std::string(SealHeader());
  // Shorter than the header and a beginning of it (an empty file too): a
  // sealed file cut short.
  if (data.size() < kHeader->size() &&
      absl::string_view(*kHeader).substr(0, data.size()) == data) {
    return absl::DataLossError(absl::StrCat(
        "'", path, "' is damaged: truncated (", data.size(), " bytes)"));
  }
  if (!absl::StartsWith(data, *kHeader)) {
    if (!message->ParseFromArray(data.data(), static_cast<int>(data.size()))) {
      return absl::DataLossError(
          absl::StrCat("'", path, "' is damaged: not a valid ", type, " file (",
                       data.size(), " bytes, no SCoE envelope)"));
    }
    return absl::OkStatus();
  }
  v1::SealedFile sealed;
  if (!sealed.ParseFromArray(data.data(), static_cast<int>(data.size()))) {
    return absl::DataLossError(absl::StrCat(
        "'", path, "' is damaged: truncated or corrupted envelope (",
        data.size(), " bytes)"));
  }
  if (sealed.payload().size() != sealed.length()) {
    return absl::DataLossError(absl::StrCat(
        "'", path, "' is damaged: truncated (", sealed.payload().size(), " of ",
        sealed.length(), " payload bytes)"));
  }
  if (Sha256Hex(sealed.payload()) != sealed.sha256()) {
    return absl::DataLossError(absl::StrCat(
        "'", path, "' is damaged: its content does not match its digest"));
  }
  if (!message->ParseFromString(sealed.payload())) {
    return absl::DataLossError(
        absl::StrCat("'", path, "' is damaged: not a valid ", type, " file"));
  }
  return absl::OkStatus();
}

absl::Status ReadSealedProto(const std::string& path,
                             google::protobuf::Message* message) {
  auto data = ReadFile(path);
  if (!data.ok()) return data.status();
  return UnsealMessage(path, *data, message);
}

}  // namespace scoe
