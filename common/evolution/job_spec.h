// Job descriptions: the presets (`paper`, `standard`, `quick`), resolution of
// a partial spec into a complete one, and validation of every field in one
// place with an error that names the field and its allowed range.
#ifndef SCOE_COMMON_EVOLUTION_JOB_SPEC_H_
#define SCOE_COMMON_EVOLUTION_JOB_SPEC_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "proto/job.pb.h"

namespace scoe {

std::vector<std::string> JobPresetNames();
// The preset as a partial spec (only the fields it sets).
absl::StatusOr<JobSpec> JobPreset(absl::string_view name);

// The longest JobSpec.name ResolveJobSpec accepts, in bytes.
inline constexpr size_t kMaxJobNameBytes = 1024;

// The largest upload of a certify job (mode "certify"), in bytes: the ONNX
// file (JobSpec.certify_onnx) and the serialized model (certify_model) each.
// Half the wire's 64 MiB (rpc::kMaxMessageBytes), so that a Submit, its
// response (which repeats the resolved spec) and GetModel stay under it;
// the project's standard network is about 0.5 MB.
inline constexpr size_t kMaxCertifyUploadBytes = size_t{32} << 20;

// preset(overrides.preset or "standard") <- overrides, then every remaining
// default, then validation. The result has every field set, the layout too.
absl::StatusOr<JobSpec> ResolveJobSpec(const JobSpec& overrides);

// Reads a JobSpec textproto file.
absl::StatusOr<JobSpec> ReadJobSpec(const std::string& path);

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_JOB_SPEC_H_
