#include "common/runner/local_runner.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/domain/text_proto.h"
#include "common/evolution/suite.h"
#include "common/learner/dqn.h"

namespace scoe {

absl::StatusOr<TrainResult> UnitRunner::RunTrain(const TrainUnit& unit) {
  auto learner = DqnLearner::FromState(unit.learner());
  if (!learner.ok()) return learner.status();
  DqnLearner& l = **learner;
  l.set_parallel(parallel_training_);
  ScenarioSpace space(l.layout());
  TrainResult out;
  for (uint64_t mask : unit.scenarios()) {
    const Scenario s = ScenarioFromMask(mask);
    if (auto st = space.Check(s); !st.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("train unit scenario ", FormatScenario(l.layout(), s),
                       ": ", st.message()));
    }
    const TrainEpisodeResult r = l.TrainEpisode(s);
    EpisodeSummary* e = out.add_episodes();
    e->set_score(r.score);
    e->set_success(r.success);
    e->set_steps(r.steps);
  }
  l.set_model_version(unit.new_model_version());
  l.SaveState(out.mutable_learner());
  return out;
}

absl::StatusOr<EvalResult> UnitRunner::RunEval(const EvalUnit& unit,
                                               const Model& model) {
  if (model.version() != unit.model_version()) {
    return absl::FailedPreconditionError(
        absl::StrCat("eval unit wants model version ", unit.model_version(),
                     ", got ", model.version()));
  }
  const std::string key = model.layout().SerializeAsString();
  if (!layout_ || key != layout_key_) {
    auto layout = LayoutFromProto(model.layout());
    if (!layout.ok()) return layout.status();
    layout_ = std::make_unique<FactoryLayout>(*layout);
    layout_key_ = key;
    net_.reset();
    evaluator_.reset();
  }
  // Versions repeat across jobs, so the weights themselves decide whether the
  // cached network is this model's.
  const bool same_net =
      net_ && net_version_ == model.version() &&
      static_cast<int>(net_->params().size()) == model.params_size() &&
      std::memcmp(net_->params().data(), model.params().data(),
                  net_->params().size() * sizeof(float)) == 0;
  if (!same_net) {
    auto net = NetworkFromModel(model, *layout_);
    if (!net.ok()) return net.status();
    net_ = std::make_unique<nn::Network>(std::move(*net));
    net_version_ = model.version();
  }
  ScenarioSpace space(*layout_);
  std::vector<uint64_t> masks(unit.scenarios().begin(), unit.scenarios().end());
  for (uint64_t m : masks) {
    const Scenario s = ScenarioFromMask(m);
    if ((m & ~layout_->AllCells()) != 0 || !space.IsValid(s)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "eval unit scenario mask ", m, " is not a valid scenario"));
    }
  }
  const int batch = std::max<int>(1, std::min<int>(masks.size(), 500));
  if (!evaluator_ || evaluator_->batch() < batch) {
    evaluator_ =
        std::make_unique<LockstepEvaluator>(*layout_, std::max(batch, 500));
  }
  std::vector<EpisodeOutcome> outcomes;
  const int64_t cuts_before = evaluator_->stats().loop_cuts;
  evaluator_->Evaluate(*net_, masks, &outcomes);
  EvalResult out;
  for (const EpisodeOutcome& o : outcomes) {
    EpisodeSummary* e = out.add_outcomes();
    e->set_score(o.score);
    e->set_success(o.success);
    e->set_steps(o.steps);
  }
  out.set_loop_cuts(
      static_cast<int>(evaluator_->stats().loop_cuts - cuts_before));
  return out;
}

absl::StatusOr<std::unique_ptr<Coordinator>> RunJob(
    const JobSpec& spec, int threads, const ProgressFn& progress) {
  auto job = Coordinator::Create(spec);
  if (!job.ok()) return job.status();
  Coordinator& c = **job;
  threads = std::max(1, threads);
  std::vector<std::unique_ptr<UnitRunner>> runners;
  for (int i = 0; i < threads; ++i)
    runners.push_back(std::make_unique<UnitRunner>());
  // A training unit runs alone (training is sequential) on runners[0], so it
  // may take the second core.
  runners[0]->set_parallel_training(threads >= 2);
  if (progress) progress(c);
  while (!c.done()) {
    std::vector<WorkUnit> units = c.TakeUnits();
    if (units.empty()) {
      if (!c.status().ok()) return c.status();
      return absl::InternalError("coordinator has no work but is not done");
    }
    std::vector<absl::StatusOr<UnitResult>> results(
        units.size(), absl::UnknownError("not run"));
    const Model& model = c.model();
    auto run = [&](size_t i, UnitRunner& runner) {
      UnitResult r;
      r.set_unit_id(units[i].unit_id());
      if (units[i].has_train()) {
        auto t = runner.RunTrain(units[i].train());
        if (!t.ok()) {
          results[i] = t.status();
          return;
        }
        *r.mutable_train() = std::move(*t);
      } else {
        auto e = runner.RunEval(units[i].eval(), model);
        if (!e.ok()) {
          results[i] = e.status();
          return;
        }
        *r.mutable_eval() = std::move(*e);
      }
      results[i] = std::move(r);
    };
    const int n = std::min<int>(threads, units.size());
    if (n <= 1) {
      for (size_t i = 0; i < units.size(); ++i) run(i, *runners[0]);
    } else {
      std::vector<std::thread> pool;
      for (int t = 0; t < n; ++t) {
        pool.emplace_back([&, t]() {
          for (size_t i = t; i < units.size(); i += n) run(i, *runners[t]);
        });
      }
      for (auto& th : pool) th.join();
    }
    for (auto& r : results) {
      if (!r.ok()) return r.status();
      if (auto s = c.Complete(*r); !s.ok()) return s;
      if (progress) progress(c);
    }
  }
  return job;
}

absl::Status WriteResults(const Coordinator& job, const std::string& dir) {
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot create '", dir, "': ", std::strerror(errno)));
  }
  const FactoryLayout& l = job.layout();
  if (auto s =
          WriteFileAtomic(dir + "/spec.textproto", ToTextProto(job.spec()));
      !s.ok()) {
    return s;
  }
  std::string curve =
      "episodes,train_seconds,mean_score,success_rate,mean_gap,model_version,"
      "distinct,mean_distance\n";
  for (const CurvePoint& p : job.curve()) {
    absl::StrAppendFormat(&curve, "%d,%.3f,%.3f,%.4f,%.3f,%d,%d,%.4f\n",
                          p.episodes(), p.train_seconds(), p.mean_score(),
                          p.success_rate(), p.mean_gap(), p.model_version(),
                          p.distinct(), p.mean_distance());
  }
  if (auto s = WriteFileAtomic(dir + "/curve.csv", curve); !s.ok()) return s;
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
  std::string hardest_csv = "rank,scenario,fitness,success\n", hardest_txt;
  int rank = 0;
  for (const ScoredScenario& h : job.hardest()) {
    const std::string sc = FormatScenario(l, ScenarioFromMask(h.scenario()));
    absl::StrAppendFormat(&hardest_csv, "%d,\"%s\",%d,%d\n", ++rank, sc,
                          h.fitness(), h.success() ? 1 : 0);
    absl::StrAppend(&hardest_txt, sc, "\n");
  }
  if (auto s = WriteFileAtomic(dir + "/hardest.csv", hardest_csv); !s.ok())
    return s;
  if (auto s = WriteFileAtomic(dir + "/hardest.txt", hardest_txt); !s.ok())
    return s;
  if (job.spec().mode() == "scoe") {
    auto suite = SuiteFromJob(job);
    if (!suite.ok()) return suite.status();
    if (auto s = WriteFileAtomic(dir + "/suite.textproto", ToTextProto(*suite));
        !s.ok()) {
      return s;
    }
  }
  if (auto s = WriteBinaryProto(dir + "/model.pb", job.model()); !s.ok())
    return s;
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
  return WriteFileAtomic(dir + "/summary.txt", summary);
}

}  // namespace scoe
