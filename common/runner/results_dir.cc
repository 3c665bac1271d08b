#include "common/runner/results_dir.h"

#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/base/text_proto.h"
#include "common/domain/scenario_index.h"
#include "common/evolution/suite.h"
#include "common/learner/dqn.h"

namespace scoe {
namespace {

constexpr char kWholeSpaceColumns[] =
    ",whole_space_success_rate,whole_space_failed,whole_space_mean_score,"
    "whole_space_mean_gap,whole_space_loop_cuts,whole_space_seconds";

// The whole-space columns of a curve point; "nan" at a snapshot that was not
// certified (readers such as numpy and pandas take it as missing).
void AppendWholeSpace(const CurvePoint& p, std::string* out) {
  if (!p.has_whole_space_success_rate()) {
    absl::StrAppend(out, ",nan,nan,nan,nan,nan,nan");
    return;
  }
  absl::StrAppendFormat(out, ",%.6f,%d,%.3f,%.3f,%d,%.3f",
                        p.whole_space_success_rate(), p.whole_space_failed(),
                        p.whole_space_mean_score(), p.whole_space_mean_gap(),
                        p.whole_space_loop_cuts(), p.whole_space_seconds());
}

// audit.csv (one row per snapshot, set and score; an undefined Spearman is
// empty), for GA jobs population.csv (the final population), and for SCoE
// jobs that certify worst1.csv (per certified snapshot, the share of the
// true worst 1% the buffer held).
absl::Status WriteAudit(const Coordinator& job, const std::string& dir) {
  std::string audit =
      "episodes,model_version,set,score,scenarios,k,spearman,top_overlap\n";
  for (const AuditRow& r : job.audit()) {
    absl::StrAppendFormat(&audit, "%d,%d,%s,%s,%d,%d,", r.episodes(),
                          r.model_version(), r.set(), r.score(), r.scenarios(),
                          r.k());
    if (r.has_spearman()) absl::StrAppendFormat(&audit, "%.6f", r.spearman());
    absl::StrAppendFormat(&audit, ",%.6f\n", r.top_overlap());
  }
  if (auto s = WriteFileAtomic(dir + "/audit.csv", audit); !s.ok()) return s;
  if (job.spec().mode() == "scoe" && job.curriculum_name() == "ga") {
    // The GA's final population: what `scoe certify --members` reads, as
    // it reads a curriculum's buffer.csv.
    std::string population = "slot,scenario\n";
    int slot = 0;
    for (uint64_t m : job.population()) {
      absl::StrAppendFormat(&population, "%d,\"%s\"\n", ++slot,
                            FormatScenario(job.layout(), ScenarioFromMask(m)));
    }
    if (auto s = WriteFileAtomic(dir + "/population.csv", population); !s.ok())
      return s;
  }
  if (job.spec().mode() != "scoe" || job.spec().eval().certify_every() <= 0) {
    return absl::OkStatus();
  }
  std::string worst =
      "episodes,model_version,worst1_scenarios,members,held,share\n";
  for (const CurvePoint& p : job.curve()) {
    if (!p.has_worst1_scenarios()) continue;
    absl::StrAppendFormat(
        &worst, "%d,%d,%d,%d,%d,%.6f\n", p.episodes(), p.model_version(),
        p.worst1_scenarios(), p.worst1_members(), p.worst1_held(),
        p.worst1_scenarios() > 0
            ? static_cast<double>(p.worst1_held()) / p.worst1_scenarios()
            : 0.0);
  }
  return WriteFileAtomic(dir + "/worst1.csv", worst);
}

}  // namespace

absl::Status WriteResults(const Coordinator& job, const std::string& dir) {
  if (auto s = MakeDirs(dir); !s.ok()) return s;
  const FactoryLayout& l = job.layout();
  // A certify job's weights are model.pb's, not the text's.
  JobSpec spec = job.spec();
  if (spec.has_certify_model()) spec.mutable_certify_model()->clear_params();
  if (auto s = WriteFileAtomic(dir + "/spec.textproto", ToTextProto(spec));
      !s.ok()) {
    return s;
  }
  // The whole-space columns exist only for jobs that certify, so the curve of
  // every other job keeps its bytes.
  const bool certify = job.spec().eval().certify_every() > 0;
  std::string curve =
      "episodes,train_seconds,mean_score,success_rate,mean_gap,model_version,"
      "distinct,mean_distance";
  if (certify) absl::StrAppend(&curve, kWholeSpaceColumns);
  absl::StrAppend(&curve, "\n");
  for (const CurvePoint& p : job.curve()) {
    absl::StrAppendFormat(&curve, "%d,%.3f,%.3f,%.4f,%.3f,%d,%d,%.4f",
                          p.episodes(), p.train_seconds(), p.mean_score(),
                          p.success_rate(), p.mean_gap(), p.model_version(),
                          p.distinct(), p.mean_distance());
    if (certify) AppendWholeSpace(p, &curve);
    absl::StrAppend(&curve, "\n");
  }
  if (auto s = WriteFileAtomic(dir + "/curve.csv", curve); !s.ok()) return s;
  if (job.spec().eval().audit_every() > 0) {
    if (auto s = WriteAudit(job, dir); !s.ok()) return s;
  }
  if (job.spec().mode() == "scoe") {
    std::string rounds =
        "round,first_episode,episodes,replayed,distinct,mean_distance\n";
    for (const RoundPoint& r : job.rounds()) {
      absl::StrAppendFormat(&rounds, "%d,%d,%d,%d,%d,%.4f\n", r.round(),
                            r.first_episode(), r.episodes(), r.replayed(),
                            r.distinct(), r.mean_distance());
    }
    if (auto s = WriteFileAtomic(dir + "/rounds.csv", rounds); !s.ok())
      return s;
  }
  std::string train = "episode,score,success,steps\n";
  int64_t i = 0;
  for (const EpisodeSummary& e : job.train_episodes()) {
    absl::StrAppendFormat(&train, "%d,%d,%d,%d\n", ++i, e.score(),
                          e.success() ? 1 : 0, e.steps());
  }
  if (auto s = WriteFileAtomic(dir + "/train.csv", train); !s.ok()) return s;
  // Scenario ids cost an enumeration of the space: built once, only when
  // there are scenarios to number, and left out (an empty id) for a space
  // too large to number.
  std::optional<ScenarioIndex> index;
  if (!job.hardest().empty()) {
    if (auto i = ScenarioIndex::Build(l); i.ok()) index.emplace(std::move(*i));
  }
  std::string hardest_csv = "rank,scenario,fitness,success,id\n", hardest_txt;
  int rank = 0;
  for (const ScoredScenario& h : job.hardest()) {
    const std::string sc = FormatScenario(l, ScenarioFromMask(h.scenario()));
    std::string id;
    if (index.has_value()) {
      auto i = index->IdOf(h.scenario());
      if (!i.ok()) return i.status();
      id = absl::StrCat(*i);
    }
    absl::StrAppendFormat(&hardest_csv, "%d,\"%s\",%d,%d,%s\n", ++rank, sc,
                          h.fitness(), h.success() ? 1 : 0, id);
    absl::StrAppend(&hardest_txt, sc, "\n");
  }
  if (auto s = WriteFileAtomic(dir + "/hardest.csv", hardest_csv); !s.ok())
    return s;
  if (auto s = WriteFileAtomic(dir + "/hardest.txt", hardest_txt); !s.ok())
    return s;
  if (job.spec().mode() == "scoe") {
    auto suite = SuiteFromJob(job, index.has_value() ? &*index : nullptr);
    if (!suite.ok()) return suite.status();
    if (auto s = WriteFileAtomic(dir + "/suite.textproto", ToTextProto(*suite));
        !s.ok()) {
      return s;
    }
  }
  if (auto s = WriteBinaryProto(dir + "/model.pb", job.model()); !s.ok())
    return s;
  // A certify job's result: the report `scoe certify --server` prints.
  if (job.certify_only()) {
    if (auto s = WriteBinaryProto(dir + "/certify.pb", job.last_certify());
        !s.ok()) {
      return s;
    }
  }
  if (auto s = WriteBinaryProto(dir + "/learner.pb", job.learner()); !s.ok())
    return s;
  const TimeBreakdown& t = job.time();
  const CurvePoint last =
      job.curve().empty() ? CurvePoint() : job.curve().back();
  std::string summary = absl::StrFormat(
      "mode %s\nseed %d\nepisodes %d\nfinal_mean_score "
      "%.3f\nfinal_success_rate %.4f\n"
      "final_mean_gap %.3f\ntrain_seconds %.3f\nreevaluate_seconds %.3f\n"
      "generation_seconds %.3f\nsnapshot_seconds %.3f\nevaluations "
      "%d\ncache_hits %d\n"
      "loop_cuts %d\ngenerations %d\n",
      job.spec().mode(), job.spec().seed(), job.episodes(), last.mean_score(),
      last.success_rate(), last.mean_gap(), t.train_seconds(),
      t.reevaluate_seconds(), t.generation_seconds(), t.snapshot_seconds(),
      t.evaluations(), t.cache_hits(), t.loop_cuts(), t.generations());
  if (job.has_buffer()) {
    // plr, accel, sfl: the curriculum and its final buffer (GA jobs keep
    // the summary they had).
    absl::StrAppendFormat(&summary, "curriculum %s\nscore %s\n",
                          job.spec().curriculum().kind(),
                          job.spec().curriculum().score());
    std::string buffer = "slot,scenario,score,last_sampled\n";
    int r = 0;
    for (const CurriculumLevel& b : job.curriculum_state().buffer()) {
      absl::StrAppendFormat(&buffer, "%d,\"%s\",%.6g,%d\n", ++r,
                            FormatScenario(l, ScenarioFromMask(b.scenario())),
                            b.score(), b.last_sampled());
    }
    if (auto s = WriteFileAtomic(dir + "/buffer.csv", buffer); !s.ok())
      return s;
  }
  return WriteFileAtomic(dir + "/summary.txt", summary);
}

}  // namespace scoe
