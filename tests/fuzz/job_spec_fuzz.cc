// Fuzzes job-spec textprotos: ParseTextProto into a JobSpec, then
// ResolveJobSpec, as `scoe run --config` and the server's Submit do.
// Invariants: a refusal is InvalidArgument with a message; an accepted spec
// has every field set and inside its documented range, and is a fixed point
// (resolving it again gives the same spec, which is what a server restart
// relies on when it reloads a persisted spec).
#include <cstddef>
#include <cstdint>

#include "absl/strings/string_view.h"
#include "common/base/text_proto.h"
#include "common/evolution/job_spec.h"
#include "google/protobuf/util/message_differencer.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace scoe;
  const absl::string_view text(reinterpret_cast<const char*>(data), size);
  JobSpec spec;
  if (absl::Status s = ParseTextProto(text, "fuzz", &spec); !s.ok()) {
    fuzz::ExpectRefusal(s, {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  auto r = ResolveJobSpec(spec);
  if (!r.ok()) {
    fuzz::ExpectRefusal(r.status(), {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  FUZZ_CHECK(r->mode() == "scoe" || r->mode() == "random");
  FUZZ_CHECK(r->has_seed() && r->has_layout() && r->has_dqn());
  FUZZ_CHECK(r->episodes() >= 1 && r->episodes() <= 10000000);
  const GaConfig& ga = r->ga();
  FUZZ_CHECK(ga.mu() >= 2 && ga.mu() <= 100000);
  FUZZ_CHECK(ga.lambda() >= 1 && ga.lambda() <= 100000);
  FUZZ_CHECK(ga.tournament() >= 1 && ga.tournament() <= ga.mu());
  FUZZ_CHECK(ga.mutation_rate() >= 0 && ga.mutation_rate() <= 1);
  FUZZ_CHECK(ga.migration_rate() >= 0 && ga.migration_rate() <= 1);
  FUZZ_CHECK(r->eval().test_count() >= 1 && r->eval().test_count() <= 100000);
  FUZZ_CHECK(r->dqn().learning_rate() >= 1e-8f &&
             r->dqn().learning_rate() <= 1.0f);

  auto again = ResolveJobSpec(*r);
  FUZZ_CHECK(again.ok());
  FUZZ_CHECK(google::protobuf::util::MessageDifferencer::Equals(*again, *r));
  return 0;
}
