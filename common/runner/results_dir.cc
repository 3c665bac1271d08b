#include "common/runner/results_dir.h"

#include <memory>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/base/text_proto.h"
#include "common/domain/scenario_index_cache.h"
#include "common/evolution/suite.h"
#include "common/learner/dqn.h"
#include "common/results/results_files.h"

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
  if (auto s = WriteFileAtomic(ResultsPath(dir, kAuditCsv), audit); !s.ok())
    return s;
  if (job.spec().mode() == "scoe" && job.curriculum_name() == "ga") {
    // The GA's final population: what `scoe certify --members` reads, as
    // it reads a curriculum's buffer.csv.
    std::string population = "slot,scenario\n";
    int slot = 0;
    for (uint64_t m : job.population()) {
      absl::StrAppendFormat(&population, "%d,\"%s\"\n", ++slot,
                            FormatScenario(job.layout(), ScenarioFromMask(m)));
    }
    if (auto s = WriteFileAtomic(ResultsPath(dir, kPopulationCsv), population);
        !s.ok())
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
  return WriteFileAtomic(ResultsPath(dir, kWorst1Csv), worst);
}

constexpr char kSplitColumns[] =
    ",training_half_success_rate,training_half_failed,sealed_success_rate,"
    "sealed_failed,members_failing";

// The sealed split's columns of a certified curve point (eval.sealed_split
// jobs), "nan" elsewhere.
void AppendSplit(const CurvePoint& p, std::string* out) {
  if (!p.has_sealed_success_rate()) {
    absl::StrAppend(out, ",nan,nan,nan,nan,nan");
    return;
  }
  absl::StrAppendFormat(out, ",%.6f,%d,%.6f,%d,%d",
                        p.training_half_success_rate(),
                        p.training_half_failed(), p.sealed_success_rate(),
                        p.sealed_failed(), p.members_failing());
}

}  // namespace

absl::Status WriteResults(const Coordinator& job, const std::string& dir) {
  if (auto s = MakeDirs(dir); !s.ok()) return s;
  const FactoryLayout& l = job.layout();
  // A certify job's weights are model.pb's, not the text's.
  JobSpec spec = job.spec();
  if (spec.has_certify_model()) spec.mutable_certify_model()->clear_params();
  if (auto s = WriteFileAtomic(ResultsPath(dir, kSpecFile), ToTextProto(spec));
      !s.ok()) {
    return s;
  }
  // The whole-space columns exist only for jobs that certify, so the curve of
  // every other job keeps its bytes.
  const bool certify = job.spec().eval().certify_every() > 0;
  std::string curve =
      "episodes,train_seconds,mean_score,success_rate,mean_gap,model_version,"
      "distinct,mean_distance";
  // The split's columns only for jobs with the sealed split, for the same
  // reason.
  const bool split = certify && job.spec().eval().sealed_split();
  if (certify) absl::StrAppend(&curve, kWholeSpaceColumns);
  if (split) absl::StrAppend(&curve, kSplitColumns);
  absl::StrAppend(&curve, "\n");
  for (const CurvePoint& p : job.curve()) {
    absl::StrAppendFormat(&curve, "%d,%.3f,%.3f,%.4f,%.3f,%d,%d,%.4f",
                          p.episodes(), p.train_seconds(), p.mean_score(),
                          p.success_rate(), p.mean_gap(), p.model_version(),
                          p.distinct(), p.mean_distance());
    if (certify) AppendWholeSpace(p, &curve);
    if (split) AppendSplit(p, &curve);
    absl::StrAppend(&curve, "\n");
  }
  if (auto s = WriteFileAtomic(ResultsPath(dir, kCurveCsv), curve); !s.ok())
    return s;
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
    if (auto s = WriteFileAtomic(ResultsPath(dir, kRoundsCsv), rounds); !s.ok())
      return s;
  }
  std::string train = "episode,score,success,steps\n";
  int64_t i = 0;
  for (const EpisodeSummary& e : job.train_episodes()) {
    absl::StrAppendFormat(&train, "%d,%d,%d,%d\n", ++i, e.score(),
                          e.success() ? 1 : 0, e.steps());
  }
  if (auto s = WriteFileAtomic(ResultsPath(dir, kTrainCsv), train); !s.ok())
    return s;
  // Scenario ids cost an enumeration of the space: the process's shared
  // index, only when there are scenarios to number, and left out (an empty
  // id) for a space too large to number.
  std::shared_ptr<const ScenarioIndex> index;
  if (!job.hardest().empty()) {
    if (auto i = SharedScenarioIndex(l); i.ok()) index = *std::move(i);
  }
  std::vector<HardestRow> hardest;
  std::string hardest_txt;
  for (const ScoredScenario& h : job.hardest()) {
    HardestRow& row = hardest.emplace_back();
    row.scenario = h.scenario();
    row.fitness = h.fitness();
    row.success = h.success();
    if (index != nullptr) {
      auto i = index->IdOf(h.scenario());
      if (!i.ok()) return i.status();
      row.id = *i;
    }
    absl::StrAppend(&hardest_txt,
                    FormatScenario(l, ScenarioFromMask(h.scenario())), "\n");
  }
  if (auto s = WriteFileAtomic(ResultsPath(dir, kHardestCsv),
                               FormatHardestCsv(l, hardest));
      !s.ok()) {
    return s;
  }
  if (auto s = WriteFileAtomic(ResultsPath(dir, kHardestTxt), hardest_txt);
      !s.ok()) {
    return s;
  }
  if (job.spec().mode() == "scoe") {
    auto suite = SuiteFromJob(job, index.get());
    if (!suite.ok()) return suite.status();
    if (auto s =
            WriteFileAtomic(ResultsPath(dir, kSuiteFile), ToTextProto(*suite));
        !s.ok()) {
      return s;
    }
  }
  if (auto s = WriteBinaryProto(ResultsPath(dir, kModelFile), job.model());
      !s.ok())
    return s;
  // A certify job's result: the report `scoe certify --server` prints.
  if (job.certify_only()) {
    if (auto s = WriteBinaryProto(ResultsPath(dir, kCertifyFile),
                                  job.last_certify());
        !s.ok()) {
      return s;
    }
  }
  if (auto s = WriteBinaryProto(ResultsPath(dir, kLearnerFile), job.learner());
      !s.ok())
    return s;
  const TimeBreakdown& t = job.time();
  const CurvePoint last =
      job.curve().empty() ? CurvePoint() : job.curve().back();
  std::vector<SummaryLine> summary = {
      {kSummaryMode, job.spec().mode()},
      {kSummarySeed, absl::StrCat(job.spec().seed())},
      {kSummaryEpisodes, absl::StrCat(job.episodes())},
      {kSummaryFinalMeanScore, absl::StrFormat("%.3f", last.mean_score())},
      {kSummaryFinalSuccessRate, absl::StrFormat("%.4f", last.success_rate())},
      {kSummaryFinalMeanGap, absl::StrFormat("%.3f", last.mean_gap())},
      {kSummaryTrainSeconds, absl::StrFormat("%.3f", t.train_seconds())},
      {kSummaryReevaluateSeconds,
       absl::StrFormat("%.3f", t.reevaluate_seconds())},
      {kSummaryGenerationSeconds,
       absl::StrFormat("%.3f", t.generation_seconds())},
      {kSummarySnapshotSeconds, absl::StrFormat("%.3f", t.snapshot_seconds())},
      {kSummaryEvaluations, absl::StrCat(t.evaluations())},
      {kSummaryCacheHits, absl::StrCat(t.cache_hits())},
      {kSummaryLoopCuts, absl::StrCat(t.loop_cuts())},
      {kSummaryGenerations, absl::StrCat(t.generations())}};
  if (job.has_buffer()) {
    // plr, accel, sfl: the curriculum and its final buffer (GA jobs keep
    // the summary they had).
    summary.push_back({kSummaryCurriculum, job.spec().curriculum().kind()});
    if (job.spec().curriculum().has_score()) {
      summary.push_back({kSummaryScore, job.spec().curriculum().score()});
    }
    if (job.curriculum_name() == "counterexample") {
      summary.push_back({kSummaryCounterexampleSeconds,
                         absl::StrFormat("%.3f", t.counterexample_seconds())});
      summary.push_back({kSummaryCounterexampleEvaluations,
                         absl::StrCat(t.counterexample_evaluations())});
    }
    std::string buffer = "slot,scenario,score,last_sampled\n";
    int r = 0;
    for (const CurriculumLevel& b : job.curriculum_state().buffer()) {
      absl::StrAppendFormat(&buffer, "%d,\"%s\",%.6g,%d\n", ++r,
                            FormatScenario(l, ScenarioFromMask(b.scenario())),
                            b.score(), b.last_sampled());
    }
    if (auto s = WriteFileAtomic(ResultsPath(dir, kBufferCsv), buffer); !s.ok())
      return s;
  }
  return WriteFileAtomic(ResultsPath(dir, kSummaryFile),
                         FormatSummary(summary));
}

}  // namespace scoe
