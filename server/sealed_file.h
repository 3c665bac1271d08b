// The envelope of the binary files the server reads back from its data
// directory (v1::SealedFile): a message's bytes with their length and SHA-256
// digest, so that a truncated or corrupted file is an error naming it rather
// than a message that parses into something else. Stateless; safe from any
// thread.
#ifndef SCOE_SERVER_SEALED_FILE_H_
#define SCOE_SERVER_SEALED_FILE_H_

#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "google/protobuf/message.h"

namespace scoe {

// The serialized v1::SealedFile holding `message`.
std::string SealMessage(const google::protobuf::Message& message);
// Parses `data`, the content of `path`, into `message`: a sealed file is
// checked (length and digest) first; anything else is read as a bare message
// (files written before the envelope). DataLoss naming `path` and what is
// wrong (truncated, digest mismatch, not a valid <type>) otherwise.
absl::Status UnsealMessage(const std::string& path, absl::string_view data,
                           google::protobuf::Message* message);
// ReadFile, then UnsealMessage.
absl::Status ReadSealedProto(const std::string& path,
                             google::protobuf::Message* message);

}  // namespace scoe

#endif  // SCOE_SERVER_SEALED_FILE_H_
