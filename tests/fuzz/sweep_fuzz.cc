// Fuzzes sweep files: ParseTextProto into a SweepSpec, then ExpandSweep, as
// `scoe sweep run|submit` and the server's SubmitSweep do (with a cap of 64
// jobs, so that an input stays fast). Invariants: a refusal is
// InvalidArgument with a message; an accepted sweep has one job per
// combination of axis values, each resolved (a fixed point of
// ResolveJobSpec), named by the hash of its spec and by a label that is a
// safe file name, all distinct; expanding again gives the same names.
#include <cstddef>
#include <cstdint>
#include <set>

#include "absl/strings/string_view.h"
#include "common/base/text_proto.h"
#include "common/evolution/job_spec.h"
#include "common/experiment/sweep.h"
#include "google/protobuf/util/message_differencer.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace scoe;
  constexpr int kMaxJobs = 64;
  const absl::string_view text(reinterpret_cast<const char*>(data), size);
  SweepSpec spec;
  if (absl::Status s = ParseTextProto(text, "fuzz", &spec); !s.ok()) {
    fuzz::ExpectRefusal(s, {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  auto e = ExpandSweep(spec, kMaxJobs);
  if (!e.ok()) {
    fuzz::ExpectRefusal(e.status(), {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  FUZZ_CHECK(!e->jobs.empty() && e->jobs.size() <= kMaxJobs);
  FUZZ_CHECK(e->fields.size() == static_cast<size_t>(spec.axes_size()));
  std::set<std::string> ids, labels;
  for (const SweepJob& j : e->jobs) {
    FUZZ_CHECK(j.values.size() == e->fields.size());
    FUZZ_CHECK(j.label == SweepLabel(e->fields, j.values));
    FUZZ_CHECK(j.label.size() <= kMaxSweepLabelBytes);
    for (char c : j.label) {
      FUZZ_CHECK(c != '/' && c != '\0' && c != ' ');
    }
    FUZZ_CHECK(j.id == JobIdOf(j.spec) && j.id.size() == 16);
    ids.insert(j.id);
    labels.insert(j.label);
    auto again = ResolveJobSpec(j.spec);
    FUZZ_CHECK(again.ok());
    FUZZ_CHECK(
        google::protobuf::util::MessageDifferencer::Equals(*again, j.spec));
  }
  FUZZ_CHECK(ids.size() == e->jobs.size() && labels.size() == e->jobs.size());
  FUZZ_CHECK(e->id == SweepIdOf(e->jobs));
  auto twice = ExpandSweep(spec, kMaxJobs);
  FUZZ_CHECK(twice.ok() && twice->id == e->id);
  return 0;
}
