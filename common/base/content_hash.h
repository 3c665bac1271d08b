// SHA-256 of bytes, as lowercase hex: the names of things that must be the
// same on every machine and in every run (a sweep's jobs, the sweep itself).
// OpenSSL's libcrypto computes it, so anyone can check a name with
// `sha256sum`.
#ifndef SCOE_COMMON_BASE_CONTENT_HASH_H_
#define SCOE_COMMON_BASE_CONTENT_HASH_H_

#include <string>

#include "absl/strings/string_view.h"

namespace scoe {

// 64 lowercase hex digits.
std::string Sha256Hex(absl::string_view data);

}  // namespace scoe

#endif  // SCOE_COMMON_BASE_CONTENT_HASH_H_
