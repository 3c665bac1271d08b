// Validation of configuration fields in one place: collects the first error,
// each naming the field (with the message's prefix, e.g. "dqn.") and its
// allowed range. Used by every config resolver.
#ifndef SCOE_COMMON_BASE_FIELD_CHECKER_H_
#define SCOE_COMMON_BASE_FIELD_CHECKER_H_

#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "absl/strings/string_view.h"

namespace scoe {

class FieldChecker {
 public:
  explicit FieldChecker(std::string prefix = "") : prefix_(std::move(prefix)) {}

  // "<prefix><field>: <value> is out of range (allowed <lo> to <hi>)".
  void Range(absl::string_view field, double value, double lo, double hi) {
    if (!(value >= lo && value <= hi)) {
      Add(absl::InvalidArgumentError(
          absl::StrFormat("%s%s: %g is out of range (allowed %g to %g)",
                          prefix_, field, value, lo, hi)));
    }
  }
  void Add(absl::Status s) {
    if (status_.ok() && !s.ok()) status_ = std::move(s);
  }
  const absl::Status& status() const { return status_; }

 private:
  std::string prefix_;
  absl::Status status_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_BASE_FIELD_CHECKER_H_
