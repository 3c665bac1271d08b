// The whole space of a layout with its optima (certify_units.h's
// WholeSpace), loaded once per process and shared, immutable, by every job
// that certifies during training on that layout: the first caller loads it
// from the optima cache or solves it on every core; later callers get the
// same object.
//
// Thread-safe: any number of threads may call SharedWholeSpace at once (a
// second caller for a layout being loaded waits for the first).
#ifndef SCOE_COMMON_EVAL_SHARED_SPACE_H_
#define SCOE_COMMON_EVAL_SHARED_SPACE_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/domain/layout.h"
#include "common/eval/certify_units.h"

namespace scoe {

// Keyed by the layout (its resolved source) and `cache_dir`, so a job told
// to use another cache still reads or writes that cache once. Errors are
// LoadWholeSpace's, and are not kept: a later call tries again.
absl::StatusOr<std::shared_ptr<const WholeSpace>> SharedWholeSpace(
    const FactoryLayout& layout, const std::string& cache_dir);

}  // namespace scoe

#endif  // SCOE_COMMON_EVAL_SHARED_SPACE_H_
