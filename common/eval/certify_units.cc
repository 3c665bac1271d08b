#include "common/eval/certify_units.h"

#include <algorithm>
#include <chrono>
#include <utility>

#include "absl/strings/str_cat.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index.h"
#include "common/domain/scenario_index_cache.h"
#include "common/eval/certify.h"
#include "common/eval/optima_cache.h"

namespace scoe {
namespace {

constexpr uint64_t kTooMany = ~uint64_t{0};  // ObstacleSetCount: over 2^63

}  // namespace

absl::StatusOr<std::vector<uint64_t>> EnumerateWholeSpace(
    const FactoryLayout& layout) {
  const ScenarioSpace space(layout);
  const uint64_t sets =
      ObstacleSetCount(space.candidates().size(), layout.num_obstacles);
  if (sets > kMaxObstacleSets) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the layout has ", sets == kTooMany ? "over 2^63" : absl::StrCat(sets),
        " obstacle sets to check (", space.candidates().size(),
        " candidate cells choose ", layout.num_obstacles,
        "); certify enumerates at most ", kMaxObstacleSets));
  }
  auto index = SharedScenarioIndex(layout);
  if (!index.ok()) return index.status();
  std::vector<uint64_t> masks = (*index)->masks();
  if (masks.empty()) {
    return absl::InvalidArgumentError(
        "the layout has no valid scenario to certify on");
  }
  return masks;
}

absl::StatusOr<WholeSpace> LoadWholeSpace(const FactoryLayout& layout,
                                          const std::string& cache_dir,
                                          int threads) {
  WholeSpace w;
  auto masks = EnumerateWholeSpace(layout);
  if (!masks.ok()) return masks.status();
  w.masks = std::move(*masks);
  const auto start = std::chrono::steady_clock::now();
  const std::string path =
      cache_dir.empty() ? "" : OptimaCachePath(cache_dir, layout);
  auto cached = path.empty() ? absl::StatusOr<std::vector<int>>(
                                   absl::NotFoundError("no cache directory"))
                             : LoadOptimaCache(path, layout, w.masks);
  if (cached.ok()) {
    w.optima = std::move(*cached);
    w.optima_source = absl::StrCat("the cache ", path);
  } else {
    auto solved = SolveAll(layout, w.masks, threads, nullptr);
    if (!solved.ok()) return solved.status();
    w.optima = std::move(*solved);
    w.optima_source = "the planner";
    if (!path.empty()) {
      const absl::Status saved =
          SaveOptimaCache(path, layout, w.masks, w.optima);
      w.optima_source =
          saved.ok()
              ? absl::StrCat("the planner, saved to ", path)
              : absl::StrCat("the planner, not cached (", saved.message(), ")");
    }
  }
  w.optima_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  return w;
}

std::vector<CertifyRange> PlanCertifyUnits(int64_t scenarios, int unit_size) {
  const int64_t size = std::max(1, unit_size);
  std::vector<CertifyRange> out;
  out.reserve((scenarios + size - 1) / size);
  for (int64_t b = 0; b < scenarios; b += size) {
    out.push_back({b, std::min(scenarios, b + size)});
  }
  return out;
}

EvalUnit MakeCertifyUnit(absl::Span<const uint64_t> masks, CertifyRange range,
                         int64_t model_version) {
  EvalUnit e;
  e.set_model_version(model_version);
  e.mutable_scenarios()->Add(masks.begin() + range.begin,
                             masks.begin() + range.end);
  return e;
}

CertifyReducer::CertifyReducer(int64_t scenarios,
                               std::vector<CertifyRange> ranges)
    : ranges_(std::move(ranges)),
      outcomes_(scenarios),
      have_(ranges_.size(), false) {}

absl::Status CertifyReducer::Add(int unit, const EvalResult& result) {
  if (unit < 0 || unit >= units()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "certify unit ", unit, " is not in the plan (0..", units() - 1, ")"));
  }
  if (have_[unit]) {
    return absl::InvalidArgumentError(
        absl::StrCat("certify unit ", unit, " is already stored"));
  }
  const CertifyRange& r = ranges_[unit];
  if (result.outcomes_size() != r.end - r.begin) {
    return absl::InvalidArgumentError(
        absl::StrCat("certify unit ", unit, ": ", result.outcomes_size(),
                     " outcomes for ", r.end - r.begin, " scenarios"));
  }
  for (int i = 0; i < result.outcomes_size(); ++i) {
    const EpisodeSummary& s = result.outcomes(i);
    outcomes_[r.begin + i] = {s.score(), s.success(), s.steps(), false};
  }
  loop_cuts_ += result.loop_cuts();
  have_[unit] = true;
  ++stored_;
  return absl::OkStatus();
}

CertifyReport CertifyReducer::Report(const FactoryLayout& layout,
                                     absl::Span<const uint64_t> masks,
                                     absl::Span<const int> optima, int worst,
                                     const ScenarioIndex* index) const {
  CertifyReport r = BuildReport(layout, masks, optima, outcomes_, worst, index);
  r.set_loop_cuts(static_cast<int32_t>(loop_cuts_));
  return r;
}

int CertifyUnitSize(const EvalProtocol& ev) {
  return ev.has_certify_unit_size() ? ev.certify_unit_size() : kCertifyUnitSize;
}

CertifyRun::CertifyRun(absl::Span<const uint64_t> masks, int unit_size,
                       int64_t model_version, int64_t* next_unit_id,
                       std::vector<WorkUnit>* ready)
    : reducer_(
          static_cast<int64_t>(masks.size()),
          PlanCertifyUnits(static_cast<int64_t>(masks.size()), unit_size)) {
  for (int k = 0; k < reducer_.units(); ++k) {
    WorkUnit u;
    u.set_unit_id((*next_unit_id)++);
    *u.mutable_eval() =
        MakeCertifyUnit(masks, reducer_.range(k), model_version);
    unit_of_[u.unit_id()] = k;
    ready->push_back(std::move(u));
  }
}

absl::Status CertifyRun::Add(int64_t unit_id, const EvalResult& result,
                             absl::string_view what) {
  auto it = unit_of_.find(unit_id);
  if (it == unit_of_.end()) {
    return absl::InternalError(
        absl::StrCat("unit ", unit_id, " is not a ", what, " unit"));
  }
  return reducer_.Add(it->second, result);
}

}  // namespace scoe
