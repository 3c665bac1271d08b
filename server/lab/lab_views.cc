#include "server/lab/lab_views.h"

#include <algorithm>
#include <cstring>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/base/fnv1a.h"
#include "common/domain/render.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index_cache.h"
#include "common/domain/smart_factory.h"
#include "common/domain/solver.h"
#include "common/eval/episode_trace.h"
#include "common/eval/evaluator.h"
#include "common/learner/dqn.h"

namespace scoe::lab {
namespace {

// Layouts kept, each with its (shared) index.
constexpr size_t kMaxLayouts = 4;

std::string Svg(const FactoryLayout& layout, uint64_t mask) {
  const Factory f(layout, mask);
  return RenderSvg(f, f.Initial());
}

void FillPath(const EpisodeTrace& tr, v1::LabPath* out) {
  out->mutable_cells()->Add(tr.cells.begin(), tr.cells.end());
  out->mutable_actions()->Add(tr.actions.begin(), tr.actions.end());
  out->mutable_rewards()->Add(tr.rewards.begin(), tr.rewards.end());
  out->set_score(tr.score);
  out->set_success(tr.success);
  out->set_steps(tr.steps);
  out->set_looped(tr.looped);
  out->set_loop_start(tr.loop_start);
  const std::vector<int> loop = LoopCells(tr);
  out->mutable_loop_cells()->Add(loop.begin(), loop.end());
}

// The network of the job's current model.
absl::StatusOr<nn::Network> NetworkOf(Hub& hub, const std::string& job_id,
                                      const FactoryLayout& layout,
                                      int64_t* version) {
  auto model = hub.CurrentModel(job_id);
  if (!model.ok()) return model.status();
  *version = (*model)->version();
  return NetworkFromModel(**model, layout);
}

}  // namespace

absl::StatusOr<std::shared_ptr<const LabViews::LayoutEntry>> LabViews::LayoutOf(
    const JobSpec& spec) {
  const std::string key = spec.layout().SerializeAsString();
  {
    absl::MutexLock lock(&mu_);
    if (auto it = layouts_.find(key); it != layouts_.end()) return it->second;
  }
  auto entry = std::make_shared<LayoutEntry>();
  if (spec.has_layout()) {
    auto l = LayoutFromProto(spec.layout());
    if (!l.ok()) return l.status();
    entry->layout = std::move(*l);
  } else {
    entry->layout = DefaultLayout();
  }
  if (auto index = SharedScenarioIndex(entry->layout); index.ok()) {
    entry->index = *std::move(index);
  }
  absl::MutexLock lock(&mu_);
  if (layouts_.size() >= kMaxLayouts) layouts_.erase(layouts_.begin());
  return layouts_.emplace(key, std::move(entry)).first->second;
}

absl::StatusOr<v1::LabPopulation> LabViews::Population(
    const std::string& job_id) {
  auto p = hub_->Progress(job_id);
  if (!p.ok()) return p.status();
  const JobSpec& spec = p->spec();
  auto entry = LayoutOf(spec);
  if (!entry.ok()) return entry.status();
  const FactoryLayout& layout = (*entry)->layout;

  v1::LabPopulation out;
  out.set_job_id(job_id);
  out.set_rows(layout.rows);
  out.set_cols(layout.cols);
  out.set_model_version(p->model_version());
  out.set_episodes(p->episodes());
  std::vector<uint64_t> masks;
  std::vector<double> fitness;
  // Jobs with a curriculum (not random, not certify).
  if (spec.mode() == "scoe") {
    const std::string kind =
        spec.curriculum().has_kind() ? spec.curriculum().kind() : "ga";
    out.set_kind(kind == "" ? "ga" : kind);
    if (out.kind() == "ga") {
      out.set_fitness_name("fitness");
      for (int i = 0; i < p->population_size(); ++i) {
        masks.push_back(p->population(i));
        fitness.push_back(i < p->fitness_size() ? p->fitness(i) : 0);
      }
    } else {
      // The counterexample buffer: its failures, then its near failures,
      // each with its greedy score when last played.
      out.set_fitness_name(kind == "counterexample"
                               ? "greedy score (failures first)"
                               : "curriculum score");
      for (const CurriculumLevel& l : p->curriculum_state().buffer()) {
        masks.push_back(l.scenario());
        fitness.push_back(l.score());
      }
    }
  }
  out.set_total(static_cast<int32_t>(masks.size()));
  if (masks.size() > static_cast<size_t>(kMaxMembers)) {
    masks.resize(kMaxMembers);
    fitness.resize(kMaxMembers);
  }
  if (masks.empty()) return out;

  int64_t version = 0;
  auto net = NetworkOf(*hub_, job_id, layout, &version);
  if (!net.ok()) return net.status();
  out.set_model_version(version);
  Fnv1a64Hasher h;
  h.Update(masks.data(), masks.size() * sizeof(uint64_t));
  h.Update(fitness.data(), fitness.size() * sizeof(double));
  const std::string key = absl::StrCat(version, ":", h.digest());
  {
    absl::MutexLock lock(&mu_);
    auto it = populations_.find(job_id);
    if (it != populations_.end() && it->second.key == key) {
      v1::LabPopulation cached = it->second.answer;
      cached.set_episodes(out.episodes());
      return cached;
    }
  }

  LockstepEvaluator ev(layout, static_cast<int>(masks.size()));
  std::vector<EpisodeOutcome> outcomes;
  ev.Evaluate(*net, masks, &outcomes);
  Solver solver(layout);
  for (size_t i = 0; i < masks.size(); ++i) {
    v1::LabMember* m = out.add_members();
    const Scenario s = ScenarioFromMask(masks[i]);
    m->set_id(-1);
    if ((*entry)->index != nullptr) {
      if (auto id = (*entry)->index->IdOf(masks[i]); id.ok()) {
        m->set_id(static_cast<int32_t>(*id));
      }
    }
    m->set_text(FormatScenario(layout, s.Canonical()));
    m->set_fitness(fitness[i]);
    m->set_score(outcomes[i].score);
    m->set_success(outcomes[i].success);
    if (auto opt = solver.OptimalScore(s); opt.ok()) {
      m->set_has_plan(true);
      m->set_optimum(*opt);
      m->set_regret(*opt - outcomes[i].score);
    }
    m->set_svg(Svg(layout, masks[i]));
  }
  absl::MutexLock lock(&mu_);
  populations_[job_id] = {key, out};
  return out;
}

absl::StatusOr<v1::LabEpisode> LabViews::Episode(const std::string& job_id,
                                                 const std::string& scenario) {
  auto p = hub_->Progress(job_id);
  if (!p.ok()) return p.status();
  auto entry = LayoutOf(p->spec());
  if (!entry.ok()) return entry.status();
  const FactoryLayout& layout = (*entry)->layout;
  const ScenarioIndex* index = (*entry)->index.get();
  if (index == nullptr) {
    return absl::FailedPreconditionError(
        "this job's layout is too large to number its scenarios");
  }
  const std::string range = absl::StrCat("an id in 0..", index->count() - 1,
                                         " (the layout's valid scenarios)");
  int64_t id = 0;
  if (scenario.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("episode needs ?scenario=ID: ", range));
  }
  if (!absl::SimpleAtoi(scenario, &id) || id < 0 || id >= index->count()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "scenario \"", scenario.substr(0, 40), "\" is not ", range));
  }
  auto mask = index->MaskOf(id);
  if (!mask.ok()) return mask.status();

  v1::LabEpisode out;
  int64_t version = 0;
  auto net = NetworkOf(*hub_, job_id, layout, &version);
  if (!net.ok()) return net.status();
  out.set_job_id(job_id);
  out.set_scenario_id(static_cast<int32_t>(id));
  const Scenario s = ScenarioFromMask(*mask);
  out.set_text(FormatScenario(layout, s.Canonical()));
  out.set_model_version(version);
  out.set_rows(layout.rows);
  out.set_cols(layout.cols);
  out.set_svg(Svg(layout, *mask));
  FillPath(TraceGreedy(*net, layout, *mask), out.mutable_greedy());
  Solver solver(layout);
  if (auto plan = solver.Solve(s); plan.ok()) {
    out.set_plan_found(true);
    out.set_optimum(plan->score);
    FillPath(TracePlan(layout, *mask, plan->plan), out.mutable_plan());
  } else if (!absl::IsNotFound(plan.status())) {
    return plan.status();
  }
  return out;
}

absl::StatusOr<v1::LabCertify> LabViews::Certify(const std::string& job_id) {
  auto p = hub_->Progress(job_id);
  if (!p.ok()) return p.status();
  v1::LabCertify out;
  out.set_job_id(job_id);
  if (!p->has_last_certify()) return out;
  auto entry = LayoutOf(p->spec());
  if (!entry.ok()) return entry.status();
  const FactoryLayout& layout = (*entry)->layout;
  out.set_certified(true);
  *out.mutable_report() = p->last_certify();
  for (const AtlasFailure& f : out.report().atlas().worst()) {
    uint64_t mask = 0;
    for (const int c : f.obstacles()) mask |= uint64_t{1} << c;
    out.add_svgs(Svg(layout, mask));
  }
  out.set_blank_svg(Svg(layout, 0));
  return out;
}

}  // namespace scoe::lab
