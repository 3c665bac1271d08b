// The registered curricula: a new one is its own file defining its factory,
// plus one line in kCurricula.
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/evolution/curriculum.h"

namespace scoe {

// Each defined in its curriculum's file.
std::unique_ptr<LevelCurriculum> MakeGaCurriculum(const JobSpec& spec);
std::unique_ptr<LevelCurriculum> MakeRandomCurriculum(const JobSpec& spec);
std::unique_ptr<LevelCurriculum> MakePlrCurriculum(const JobSpec& spec);
std::unique_ptr<LevelCurriculum> MakeAccelCurriculum(const JobSpec& spec);
std::unique_ptr<LevelCurriculum> MakeSflCurriculum(const JobSpec& spec);
std::unique_ptr<LevelCurriculum> MakeCounterexampleCurriculum(
    const JobSpec& spec);
absl::Status ResolveGaCurriculum(const std::string& mode, Curriculum* cur);
absl::Status ResolveBufferCurriculum(const std::string& mode, Curriculum* cur);
absl::Status ResolveCounterexampleCurriculum(const std::string& mode,
                                             Curriculum* cur);

namespace {

struct Registration {
  const char* name;
  std::unique_ptr<LevelCurriculum> (*make)(const JobSpec& spec);
  // Fills the defaults of the job's `curriculum` fields and checks them, for
  // a curriculum that curriculum.kind selects; null for one that a mode
  // selects (random).
  absl::Status (*resolve)(const std::string& mode, Curriculum* cur);
};

// clang-format off
constexpr Registration kCurricula[] = {
    {"ga", MakeGaCurriculum, ResolveGaCurriculum},
    {"random", MakeRandomCurriculum, nullptr},
    {"plr", MakePlrCurriculum, ResolveBufferCurriculum},
    {"accel", MakeAccelCurriculum, ResolveBufferCurriculum},
    {"sfl", MakeSflCurriculum, ResolveBufferCurriculum},
    {"counterexample", MakeCounterexampleCurriculum, ResolveCounterexampleCurriculum},
};
// clang-format on

std::vector<std::string> KindNames() {
  std::vector<std::string> out;
  for (const Registration& r : kCurricula) {
    if (r.resolve != nullptr) out.push_back(r.name);
  }
  return out;
}

}  // namespace

std::string CurriculumNameOf(const JobSpec& spec) {
  // A certify job trains nothing: the random curriculum stands in, and none
  // of its phases runs (Coordinator::Next).
  if (spec.mode() == "random" || spec.mode() == "certify") return "random";
  return spec.curriculum().kind().empty() ? "ga" : spec.curriculum().kind();
}

absl::Status ResolveCurriculumSpec(const std::string& mode, Curriculum* cur) {
  const std::string kind = cur->kind().empty() ? "ga" : cur->kind();
  for (const Registration& r : kCurricula) {
    if (r.resolve != nullptr && kind == r.name) return r.resolve(mode, cur);
  }
  return absl::InvalidArgumentError(
      absl::StrCat("curriculum.kind: '", cur->kind(),
                   "' (allowed: ", absl::StrJoin(KindNames(), ", "), ")"));
}

std::vector<std::string> CurriculumNames() {
  std::vector<std::string> out;
  for (const Registration& r : kCurricula) out.push_back(r.name);
  return out;
}

absl::StatusOr<std::unique_ptr<LevelCurriculum>> MakeCurriculum(
    const JobSpec& spec) {
  const std::string name = CurriculumNameOf(spec);
  for (const Registration& r : kCurricula) {
    if (name == r.name) return r.make(spec);
  }
  return absl::InvalidArgumentError(
      absl::StrCat("curriculum '", name, "' is not registered (registered: ",
                   absl::StrJoin(CurriculumNames(), ", "), ")"));
}

}  // namespace scoe
