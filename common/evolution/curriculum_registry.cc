// The registered curricula: a new one is its own file defining its factory,
// plus one line in kCurricula.
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/evolution/curriculum.h"

namespace scoe {

std::unique_ptr<LevelCurriculum> MakeGaCurriculum(const JobSpec& spec);
std::unique_ptr<LevelCurriculum> MakeRandomCurriculum(const JobSpec& spec);
std::unique_ptr<LevelCurriculum> MakePlrCurriculum(const JobSpec& spec);
std::unique_ptr<LevelCurriculum> MakeAccelCurriculum(const JobSpec& spec);
std::unique_ptr<LevelCurriculum> MakeSflCurriculum(const JobSpec& spec);

namespace {

struct Registration {
  const char* name;
  std::unique_ptr<LevelCurriculum> (*make)(const JobSpec& spec);
};

constexpr Registration kCurricula[] = {
    {"ga", MakeGaCurriculum},   {"random", MakeRandomCurriculum},
    {"plr", MakePlrCurriculum}, {"accel", MakeAccelCurriculum},
    {"sfl", MakeSflCurriculum},
};

}  // namespace

std::string CurriculumNameOf(const JobSpec& spec) {
  if (spec.mode() == "random") return "random";
  return spec.curriculum().kind().empty() ? "ga" : spec.curriculum().kind();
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
