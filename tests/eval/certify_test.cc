// Exhaustive certification (common/eval/certify.h) and the optima cache
// (common/eval/optima_cache.h): the enumerated space is exactly the valid
// scenarios; certify's figures equal a naive loop (one greedy episode at a
// time, the planner per scenario) at every thread count and batch size; the
// quantiles and CVaR against hand-computed values; hardest.csv parsing and
// ranking; the cache's round trip and its refusals; certification as
// evaluation units (common/eval/certify_units.h): the plan covers the space
// once, and the reducer gives `scoe certify`'s report.
#include "common/eval/certify.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "common/base/text_proto.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index.h"
#include "common/domain/solver.h"
#include "common/eval/certify_units.h"
#include "common/eval/optima_cache.h"
#include "common/learner/dqn.h"
#include "common/results/results_files.h"
#include "common/runner/unit_runner.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"
#include "tests/testing/small_layout.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;

FactoryLayout Small(int max_steps = 30) {
  auto l = ParseLayout(kSmallLayout, "small");
  EXPECT_TRUE(l.ok()) << l.status();
  FactoryLayout out = *l;
  EXPECT_TRUE(SetMaxSteps(max_steps, &out).ok());
  return out;
}

// The `fast` learner with a small network (what `scoe train --preset fast
// --config` with the overrides gives).
DqnConfig SmallConfig() {
  auto c = DqnPreset("fast");
  EXPECT_TRUE(c.ok());
  DqnConfig overrides;
  EXPECT_TRUE(
      ParseTextProto(kSmallFastOverrides, "overrides", &overrides).ok());
  c->MergeFrom(overrides);
  return *c;
}

// A learner trained briefly: on the small layout, a policy that succeeds on
// some scenarios and fails (looping or colliding) on others.
Model BrieflyTrained(const FactoryLayout& l, int episodes,
                     DqnConfig config = SmallConfig()) {
  auto learner = DqnLearner::Create(config, l, 3);
  EXPECT_TRUE(learner.ok()) << learner.status();
  ScenarioSpace space(l);
  Rng rng = Rng::Derive(3, "train-scenarios");  // as `scoe train --seed 3`
  for (int i = 0; i < episodes; ++i) {
    (*learner)->TrainEpisode(space.Sample(rng));
  }
  return (*learner)->ExportModel();
}

nn::Network MustNet(const Model& m, const FactoryLayout& l) {
  auto net = NetworkFromModel(m, l);
  EXPECT_TRUE(net.ok()) << net.status();
  return *net;
}

TEST(CertifyTest, TheSpaceIsEveryValidScenarioOnce) {
  const FactoryLayout& l = DefaultLayout();
  ScenarioSpace space(l);
  const std::vector<uint64_t> masks = space.EnumerateMasks();
  EXPECT_EQ(masks.size(), 229765u);  // docs/domain.md, `scoe scenario count`
  // Brute force over every 4-set of grid cells, with the full rule check.
  int64_t valid = 0;
  for (int a = 0; a < l.num_cells; ++a)
    for (int b = a + 1; b < l.num_cells; ++b)
      for (int c = b + 1; c < l.num_cells; ++c)
        for (int d = c + 1; d < l.num_cells; ++d) {
          Scenario s;
          s.size = 4;
          s.cells = {static_cast<uint8_t>(a), static_cast<uint8_t>(b),
                     static_cast<uint8_t>(c), static_cast<uint8_t>(d)};
          valid += space.IsValid(s);
        }
  EXPECT_EQ(valid, static_cast<int64_t>(masks.size()));
  absl::flat_hash_set<uint64_t> distinct(masks.begin(), masks.end());
  EXPECT_EQ(distinct.size(), masks.size());
  for (uint64_t m : masks) ASSERT_TRUE(space.IsValid(ScenarioFromMask(m)));
  // Canonical order: the sorted cell lists increase lexicographically.
  for (size_t i = 1; i < masks.size(); ++i) {
    const Scenario p = ScenarioFromMask(masks[i - 1]);
    const Scenario q = ScenarioFromMask(masks[i]);
    ASSERT_TRUE(
        std::lexicographical_compare(p.cells.begin(), p.cells.begin() + 4,
                                     q.cells.begin(), q.cells.begin() + 4))
        << i;
  }
}

TEST(CertifyTest, QuantilesAndCvarByHand) {
  std::vector<double> ten;
  for (int i = 10; i >= 1; --i) ten.push_back(i);  // unsorted on purpose
  const Distribution d = Summarize(ten, /*low_is_bad=*/true);
  EXPECT_EQ(d.count(), 10);
  EXPECT_DOUBLE_EQ(d.mean(), 5.5);
  EXPECT_DOUBLE_EQ(d.min(), 1);
  EXPECT_DOUBLE_EQ(d.max(), 10);
  // h = 9q: p1 at h 0.09, p5 at 0.45, p25 at 2.25, p50 at 4.5, p75 at 6.75,
  // p95 at 8.55, p99 at 8.91 (values v[h] = h + 1 between neighbours).
  EXPECT_DOUBLE_EQ(d.p1(), 1.09);
  EXPECT_DOUBLE_EQ(d.p5(), 1.45);
  EXPECT_DOUBLE_EQ(d.p25(), 3.25);
  EXPECT_DOUBLE_EQ(d.p50(), 5.5);
  EXPECT_DOUBLE_EQ(d.p75(), 7.75);
  EXPECT_DOUBLE_EQ(d.p95(), 9.55);
  EXPECT_DOUBLE_EQ(d.p99(), 9.91);
  // ceil(10 * 0.01) = ceil(10 * 0.05) = 1 scenario: the lowest.
  EXPECT_DOUBLE_EQ(d.cvar1(), 1);
  EXPECT_DOUBLE_EQ(d.cvar5(), 1);
  const Distribution g = Summarize(ten, /*low_is_bad=*/false);
  EXPECT_DOUBLE_EQ(g.cvar1(), 10);
  EXPECT_DOUBLE_EQ(g.cvar5(), 10);

  // 0..199: the worst 1% is 2 values, the worst 5% 10 values.
  std::vector<double> v;
  for (int i = 0; i < 200; ++i) v.push_back((i * 37) % 200);  // a permutation
  const Distribution s = Summarize(v, true);
  EXPECT_DOUBLE_EQ(s.cvar1(), 0.5);  // (0 + 1) / 2
  EXPECT_DOUBLE_EQ(s.cvar5(), 4.5);  // (0 + ... + 9) / 10
  EXPECT_DOUBLE_EQ(s.p50(), 99.5);   // h = 99.5
  EXPECT_DOUBLE_EQ(s.p1(), 1.99);    // h = 1.99
  const Distribution u = Summarize(v, false);
  EXPECT_DOUBLE_EQ(u.cvar1(), 198.5);  // (199 + 198) / 2
  EXPECT_DOUBLE_EQ(u.cvar5(), 194.5);  // (199 + ... + 190) / 10

  // 250 values: ceil(2.5) = 3 and ceil(12.5) = 13 in the tails; ties.
  std::vector<double> w(250, 7);
  w[0] = -5;
  w[1] = -2;
  w[2] = 1;
  const Distribution t = Summarize(w, true);
  EXPECT_DOUBLE_EQ(t.cvar1(), (-5 - 2 + 1) / 3.0);
  EXPECT_DOUBLE_EQ(t.cvar5(), (-5 - 2 + 1 + 10 * 7) / 13.0);
  EXPECT_DOUBLE_EQ(t.p1(), 1 + 0.49 * 6);  // h = 2.49: between 1 and 7
  EXPECT_DOUBLE_EQ(t.p50(), 7);

  const Distribution one = Summarize({42}, true);
  EXPECT_DOUBLE_EQ(one.p1(), 42);
  EXPECT_DOUBLE_EQ(one.p99(), 42);
  EXPECT_DOUBLE_EQ(one.cvar1(), 42);
  EXPECT_EQ(Summarize({}, true).count(), 0);
}

// What certify computes, the slow way: the planner one scenario at a time,
// one greedy episode at a time stepped to its end (no loop detection).
struct Naive {
  std::vector<int> optima;
  std::vector<EpisodeOutcome> outcomes;
};

Naive NaiveLoop(const FactoryLayout& l, nn::Network& net,
                const std::vector<uint64_t>& masks) {
  Naive n;
  Solver solver(l);
  for (uint64_t m : masks) {
    auto s = solver.OptimalScore(ScenarioFromMask(m));
    n.optima.push_back(s.ok() ? *s : kNoPlan);
    n.outcomes.push_back(EvaluateOne(net, l, m, /*loop_detection=*/false));
  }
  return n;
}

void ExpectReportMatchesNaive(const FactoryLayout& l,
                              const std::vector<uint64_t>& masks,
                              const Naive& n, const CertifyReport& r) {
  int successes = 0, without_plan = 0;
  double score_sum = 0, gap_sum = 0;
  int gaps = 0;
  for (size_t i = 0; i < masks.size(); ++i) {
    successes += n.outcomes[i].success;
    score_sum += n.outcomes[i].score;
    if (n.optima[i] == kNoPlan) {
      ++without_plan;
    } else {
      gap_sum += n.optima[i] - n.outcomes[i].score;
      ++gaps;
    }
  }
  EXPECT_EQ(r.scenarios(), static_cast<int>(masks.size()));
  EXPECT_EQ(r.successes(), successes);
  EXPECT_EQ(r.failed(), static_cast<int>(masks.size()) - successes);
  EXPECT_EQ(r.without_plan(), without_plan);
  EXPECT_NEAR(r.score().mean(), score_sum / masks.size(), 1e-9);
  EXPECT_NEAR(r.gap().mean(), gaps ? gap_sum / gaps : 0, 1e-9);
  EXPECT_EQ(r.gap().count(), gaps);
  // The worst list: sort every scenario by (score, enumeration index).
  std::vector<int> order(masks.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return std::make_pair(n.outcomes[a].score, a) <
           std::make_pair(n.outcomes[b].score, b);
  });
  ASSERT_EQ(r.worst_size(), std::min<int>(masks.size(), 10));
  for (int k = 0; k < r.worst_size(); ++k) {
    const int i = order[k];
    const CertifiedScenario& w = r.worst(k);
    EXPECT_EQ(w.scenario(), FormatScenario(l, ScenarioFromMask(masks[i]))) << k;
    EXPECT_EQ(w.score(), n.outcomes[i].score);
    EXPECT_EQ(w.success(), n.outcomes[i].success);
    EXPECT_EQ(w.steps(), n.outcomes[i].steps);
    EXPECT_EQ(w.has_plan(), n.optima[i] != kNoPlan);
    if (w.has_plan()) {
      EXPECT_EQ(w.optimum(), n.optima[i]);
      EXPECT_EQ(w.gap(), n.optima[i] - n.outcomes[i].score);
    }
    int lower = 0;
    for (const EpisodeOutcome& o : n.outcomes) lower += o.score < w.score();
    EXPECT_EQ(w.rank(), lower + 1);
  }
}

TEST(CertifyTest, EqualsANaiveLoopOnASmallLayout) {
  const Model model = BrieflyTrained(Small(), 500);
  // max_steps 12 leaves some valid scenarios without a plan that fits.
  for (int max_steps : {30, 12}) {
    SCOPED_TRACE(absl::StrCat("max_steps ", max_steps));
    const FactoryLayout l = Small(max_steps);
    const std::vector<uint64_t> masks = ScenarioSpace(l).EnumerateMasks();
    ASSERT_EQ(masks.size(), 48u);
    nn::Network net = MustNet(model, l);
    const Naive n = NaiveLoop(l, net, masks);
    int successes = 0, no_plan = 0;
    for (size_t i = 0; i < masks.size(); ++i) {
      successes += n.outcomes[i].success;
      no_plan += n.optima[i] == kNoPlan;
    }
    // The comparison means something: both outcomes occur.
    if (max_steps == 30) {
      EXPECT_GT(successes, 0);
      EXPECT_EQ(no_plan, 0);
    } else {
      EXPECT_GT(no_plan, 0);
      EXPECT_LT(no_plan, static_cast<int>(masks.size()));
    }
    EXPECT_LT(successes, static_cast<int>(masks.size()));
    for (int threads : {1, 3}) {
      for (int batch : {1, 7, 500}) {
        SCOPED_TRACE(absl::StrCat("threads ", threads, " batch ", batch));
        auto optima = SolveAll(l, masks, threads, nullptr);
        ASSERT_TRUE(optima.ok()) << optima.status();
        EXPECT_EQ(*optima, n.optima);
        const std::vector<EpisodeOutcome> outcomes =
            EvaluateAll(l, net, masks, threads, batch, nullptr);
        ASSERT_EQ(outcomes.size(), masks.size());
        for (size_t i = 0; i < masks.size(); ++i) {
          ASSERT_EQ(outcomes[i].score, n.outcomes[i].score) << i;
          ASSERT_EQ(outcomes[i].success, n.outcomes[i].success) << i;
          ASSERT_EQ(outcomes[i].steps, n.outcomes[i].steps) << i;
        }
        ExpectReportMatchesNaive(l, masks, n,
                                 BuildReport(l, masks, *optima, outcomes, 10));
      }
    }
  }
}

TEST(CertifyTest, EqualsANaiveLoopOnPartOfTheDefaultSpace) {
  const FactoryLayout& l = DefaultLayout();
  std::vector<uint64_t> all = ScenarioSpace(l).EnumerateMasks();
  // Every 800th scenario: 288 from all over the space, in canonical order.
  std::vector<uint64_t> masks;
  for (size_t i = 0; i < all.size(); i += 800) masks.push_back(all[i]);
  DqnConfig c = SmallConfig();
  c.mutable_network()->set_conv_layers(2);
  nn::Network net = MustNet(BrieflyTrained(l, 30, c), l);
  const Naive n = NaiveLoop(l, net, masks);
  auto optima = SolveAll(l, masks, 2, nullptr);
  ASSERT_TRUE(optima.ok());
  EXPECT_EQ(*optima, n.optima);
  const auto outcomes = EvaluateAll(l, net, masks, 2, 64, nullptr);
  ExpectReportMatchesNaive(l, masks, n,
                           BuildReport(l, masks, *optima, outcomes, 10));
}

TEST(CertifyTest, ProgressReachesTheTotal) {
  const FactoryLayout l = Small();
  const std::vector<uint64_t> masks = ScenarioSpace(l).EnumerateMasks();
  nn::Network net = MustNet(BrieflyTrained(l, 5), l);
  int64_t last_done = 0, last_total = -1;
  std::string stages;  // first letters of the stages, in order
  auto progress = [&](absl::string_view stage, int64_t done, int64_t total) {
    if (stages.empty() || stages.back() != stage[0]) {
      stages += stage[0];
      last_done = 0;
    }
    EXPECT_GE(done, last_done);  // never goes back
    EXPECT_LE(done, total);
    last_done = done;
    last_total = total;
  };
  ASSERT_TRUE(SolveAll(l, masks, 2, progress).ok());
  EXPECT_EQ(last_done, static_cast<int64_t>(masks.size()));
  EvaluateAll(l, net, masks, 2, 16, progress);
  EXPECT_EQ(last_done, last_total);
  EXPECT_EQ(stages, "oa");  // "optima", then "agent"
}

TEST(CertifyTest, SolveAllRefusesAnInvalidScenario) {
  const FactoryLayout& l = DefaultLayout();
  // An obstacle on the start (1, 1).
  const uint64_t bad = (1ULL << 9) | (1ULL << 20) | (1ULL << 30) | (1ULL << 40);
  auto s = SolveAll(l, {bad}, 1, nullptr);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.status().message(), HasSubstr("start"));
}

// Scenario scores set by hand, to check ranks and the worst-1% cut.
TEST(CertifyTest, HardestRanksAndTheWorstPercent) {
  const FactoryLayout& l = DefaultLayout();
  std::vector<uint64_t> masks = ScenarioSpace(l).EnumerateMasks();
  masks.resize(250);  // worst 1%: ceil(2.5) = 3 scenarios
  std::vector<EpisodeOutcome> outcomes(250);
  std::vector<int> optima(250, 1800);
  for (int i = 0; i < 250; ++i) outcomes[i].score = 1000 + i;
  outcomes[17].score = -500;  // the worst
  outcomes[90].score = -200;  // tied second
  outcomes[91].score = -200;
  outcomes[200].score = -100;  // fourth: not in the worst 1%
  const CertifyReport r = BuildReport(l, masks, optima, outcomes, 4);
  ASSERT_EQ(r.worst_size(), 4);
  EXPECT_EQ(r.worst(0).rank(), 1);
  EXPECT_EQ(r.worst(0).gap(), 2300);
  EXPECT_EQ(r.worst(1).rank(), 2);
  EXPECT_EQ(r.worst(2).rank(), 2);  // equal scores share the rank
  EXPECT_EQ(r.worst(1).scenario(),
            FormatScenario(l, ScenarioFromMask(masks[90])));  // index order
  EXPECT_EQ(r.worst(3).rank(), 4);
  auto h = CheckHardest(l, masks, optima, outcomes,
                        {masks[200], masks[91], masks[17], masks[5]});
  ASSERT_TRUE(h.ok()) << h.status();
  EXPECT_EQ(h->count(), 4);
  EXPECT_EQ(h->worst1_size(), 3);
  EXPECT_EQ(h->worst1_threshold(), -200);
  EXPECT_EQ(h->in_worst1(), 2);  // masks[91] and masks[17]
  ASSERT_EQ(h->scenarios_size(), 4);
  EXPECT_EQ(h->scenarios(0).rank(), 4);
  EXPECT_EQ(h->scenarios(1).rank(), 2);
  EXPECT_EQ(h->scenarios(2).rank(), 1);
  // Below 1005: 1000..1004 and the four negative scores.
  EXPECT_EQ(h->scenarios(3).rank(), 10);
  EXPECT_FALSE(CheckHardest(l, masks, optima, outcomes,
                            {ScenarioSpace(l).EnumerateMasks().back()})
                   .ok());  // not among the certified scenarios
  // Without an index no ids; with the layout's, each scenario's id (here its
  // position: the masks are a prefix of the enumeration).
  EXPECT_FALSE(r.worst(0).has_id());
  auto index = ScenarioIndex::Build(l);
  ASSERT_TRUE(index.ok());
  const CertifyReport with_ids =
      BuildReport(l, masks, optima, outcomes, 4, &*index);
  EXPECT_EQ(with_ids.worst(0).id(), 17);
  EXPECT_EQ(with_ids.worst(1).id(), 90);
  EXPECT_EQ(with_ids.worst(2).id(), 91);
  EXPECT_EQ(with_ids.worst(3).id(), 200);
  auto hi =
      CheckHardest(l, masks, optima, outcomes, {masks[91], masks[5]}, &*index);
  ASSERT_TRUE(hi.ok());
  EXPECT_EQ(hi->scenarios(0).id(), 91);
  EXPECT_EQ(hi->scenarios(1).id(), 5);
}

TEST(CertifyTest, ParsesAResultsDirectorysHardestCsv) {
  const FactoryLayout& l = DefaultLayout();
  auto ok = ParseHardestCsv(l,
                            "rank,scenario,fitness,success\n"
                            "1,\"0,0;2,2;4,4;5,5\",-1210,0\n"
                            "2,\"2,6;4,4;5,1;6,6\",1690,1\r\n",
                            "h.csv");
  ASSERT_TRUE(ok.ok()) << ok.status();
  ASSERT_EQ(ok->size(), 2u);
  EXPECT_EQ((*ok)[0], ParseScenario(l, "0,0;2,2;4,4;5,5")->Mask());
  // The format since ids: an id column last, checked against the layout's
  // index when one is given; empty when the writer could not number.
  auto index = ScenarioIndex::Build(l);
  ASSERT_TRUE(index.ok());
  const uint64_t m0 = ParseScenario(l, "0,0;2,2;4,4;5,5")->Mask();
  const int64_t id0 = *index->IdOf(m0);
  const std::string with_ids = absl::StrCat(
      "rank,scenario,fitness,success,id\n1,\"0,0;2,2;4,4;5,5\",-1210,0,", id0,
      "\n2,\"2,6;4,4;5,1;6,6\",1690,1,\r\n");
  const ScenarioIndex* const with_and_without[] = {nullptr, &*index};
  for (const ScenarioIndex* i : with_and_without) {
    auto ids = ParseHardestCsv(l, with_ids, "h.csv", i);
    ASSERT_TRUE(ids.ok()) << ids.status();
    EXPECT_EQ(*ids, *ok);
  }
  const std::string wrong = absl::StrCat(
      "rank,scenario,fitness,success,id\n1,\"0,0;2,2;4,4;5,5\",-1210,0,",
      id0 + 1, "\n");
  EXPECT_TRUE(ParseHardestCsv(l, wrong, "h.csv").ok());  // no index: syntax
  auto refused = ParseHardestCsv(l, wrong, "h.csv", &*index);
  ASSERT_FALSE(refused.ok());
  EXPECT_THAT(refused.status().message(),
              HasSubstr(absl::StrCat("h.csv line 2: id ", id0 + 1,
                                     " is not the id of scenario "
                                     "\"0,0;2,2;4,4;5,5\" (",
                                     id0, " in the model's layout)")));
  struct Bad {
    const char* text;
    const char* message;
  };
  for (const Bad& b : std::vector<Bad>{
           {"", "line 1: \"\" is not the header"},
           {"scenario\n0,0;2,2;4,4;5,5\n", "line 1"},
           {"rank,scenario,fitness,success\n", "has no scenarios"},
           {"rank,scenario,fitness,success\n1,0,0;2,2;4,4;5,5,3,0\n",
            "line 2: \"1,0,0;2,2;4,4;5,5,3,0\" is not a row"},
           {"rank,scenario,fitness,success\n1,\"0,0;2,2;4,4;5,5\",x,0\n",
            "line 2"},
           {"rank,scenario,fitness,success\n1,\"0,0;2,2;4,4;5,5\",3,2\n",
            "is not a row"},
           {"rank,scenario,fitness,success\n1,\"0,0;2,2;4,4;5,5\",3\n",
            "is not a row"},
           {"rank,scenario,fitness,success\n1,\"0,0;2,2;4,4;5,5\",3,0\n"
            "2,\"0,0;2,2;4,4;9,5\",3,0\n",
            "line 3: scenario \"0,0;2,2;4,4;9,5\": cell (9, 5) is outside"},
           {"rank,scenario,fitness,success\n1,\"0,0;2,2;4,4\",3,0\n",
            "3 cells given"},
           {"rank,scenario,fitness,success\n1,\"0,0;1,1;4,4;5,5\",3,0\n",
            "not a valid scenario of the model's layout: obstacle on the "
            "agent's start"},
           // An id column needs the header that names it, and a number.
           {"rank,scenario,fitness,success\n1,\"0,0;2,2;4,4;5,5\",3,0,4\n",
            "is not a row"},
           {"rank,scenario,fitness,success,id\n1,\"0,0;2,2;4,4;5,5\",3,0\n",
            "is not a row"},
           {"rank,scenario,fitness,success,id\n1,\"0,0;2,2;4,4;5,5\",3,0,x\n",
            "is not a row"},
           {"rank,scenario,fitness,success,id\n1,\"0,0;2,2;4,4;5,5\",3,0,-1\n",
            "is not a row"},
           {"rank,scenario,id\n", "line 1"},
       }) {
    auto r = ParseHardestCsv(l, b.text, "h.csv");
    ASSERT_FALSE(r.ok()) << b.text;
    EXPECT_THAT(r.status().message(), HasSubstr(b.message)) << b.text;
    EXPECT_THAT(r.status().message(), HasSubstr("h.csv")) << b.text;
  }
}

class OptimaCacheTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* tmp = std::getenv("TEST_TMPDIR");
    dir_ = absl::StrCat(tmp != nullptr ? tmp : "/tmp", "/scoe_optima_test_",
                        getpid(), "/sub");
    layout_ = Small();
    masks_ = ScenarioSpace(layout_).EnumerateMasks();
    auto optima = SolveAll(layout_, masks_, 1, nullptr);
    ASSERT_TRUE(optima.ok());
    optima_ = *optima;
    path_ = OptimaCachePath(dir_, layout_);
  }
  void TearDown() override {
    std::remove(path_.c_str());
    std::remove(dir_.c_str());
  }
  std::string dir_, path_;
  FactoryLayout layout_;
  std::vector<uint64_t> masks_;
  std::vector<int> optima_;
};

TEST_F(OptimaCacheTest, RoundTripAndRefusals) {
  EXPECT_TRUE(
      absl::IsNotFound(LoadOptimaCache(path_, layout_, masks_).status()));
  ASSERT_TRUE(SaveOptimaCache(path_, layout_, masks_, optima_).ok());
  auto back = LoadOptimaCache(path_, layout_, masks_);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, optima_);

  // Another layout has another file name, and this file refuses it.
  const FactoryLayout other = Small(20);
  EXPECT_NE(OptimaCachePath(dir_, other), path_);
  EXPECT_THAT(LoadOptimaCache(path_, other, masks_).status().message(),
              HasSubstr("another layout"));
  // Another scenario list.
  std::vector<uint64_t> swapped = masks_;
  std::swap(swapped[0], swapped[1]);
  EXPECT_THAT(LoadOptimaCache(path_, layout_, swapped).status().message(),
              HasSubstr("another order"));
  std::vector<uint64_t> fewer(masks_.begin(), masks_.end() - 1);
  EXPECT_THAT(LoadOptimaCache(path_, layout_, fewer).status().message(),
              HasSubstr("the layout has 47"));

  // A changed optimum fails the digest; garbage is not an OptimaCache.
  OptimaCache cache;
  ASSERT_TRUE(ReadBinaryProto(path_, &cache).ok());
  cache.set_optimum(3, cache.optimum(3) - 1);
  ASSERT_TRUE(WriteBinaryProto(path_, cache).ok());
  EXPECT_THAT(LoadOptimaCache(path_, layout_, masks_).status().message(),
              HasSubstr("digest"));
  cache.set_optimum(3, cache.optimum(3) + 1);
  cache.set_format_version(2);
  ASSERT_TRUE(WriteBinaryProto(path_, cache).ok());
  EXPECT_THAT(LoadOptimaCache(path_, layout_, masks_).status().message(),
              HasSubstr("format_version 2"));
  ASSERT_TRUE(WriteFileAtomic(path_, "\xff\xff\xff garbage").ok());
  auto garbage = LoadOptimaCache(path_, layout_, masks_);
  ASSERT_FALSE(garbage.ok());
  EXPECT_FALSE(absl::IsNotFound(garbage.status()));
  EXPECT_THAT(garbage.status().message(), HasSubstr(path_));
}

TEST(OptimaCacheDirTest, FollowsXdgThenHome) {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  const char* home = std::getenv("HOME");
  const std::string old_xdg = xdg ? xdg : "", old_home = home ? home : "";
  setenv("XDG_CACHE_HOME", "/x/cache", 1);
  setenv("HOME", "/h", 1);
  EXPECT_EQ(DefaultCacheDir(), "/x/cache/scoe");
  setenv("XDG_CACHE_HOME", "relative", 1);  // the spec says: ignore it
  EXPECT_EQ(DefaultCacheDir(), "/h/.cache/scoe");
  unsetenv("XDG_CACHE_HOME");
  EXPECT_EQ(DefaultCacheDir(), "/h/.cache/scoe");
  unsetenv("HOME");
  EXPECT_EQ(DefaultCacheDir(), "");
  if (xdg) setenv("XDG_CACHE_HOME", old_xdg.c_str(), 1);
  if (home) setenv("HOME", old_home.c_str(), 1);
}

// ---- Certification as evaluation units (certify_units.h) ----

TEST(CertifyUnitsTest, ThePlanCoversEveryValidScenarioOnceInOrder) {
  for (const FactoryLayout& l : {Small(), DefaultLayout()}) {
    auto space = EnumerateWholeSpace(l);
    ASSERT_TRUE(space.ok()) << space.status();
    EXPECT_EQ(*space, ScenarioSpace(l).EnumerateMasks());
    for (int size : {1, 7, kCertifyUnitSize, 1 << 20}) {
      SCOPED_TRACE(absl::StrCat(space->size(), " scenarios, units of ", size));
      if (size == 1 && space->size() > 1000) continue;
      const std::vector<CertifyRange> plan =
          PlanCertifyUnits(space->size(), size);
      EXPECT_EQ(plan.size(), (space->size() + size - 1) / size);
      std::vector<uint64_t> seen;
      for (const CertifyRange& r : plan) {
        EXPECT_LE(r.end - r.begin, size);
        EXPECT_GT(r.end, r.begin);
        const EvalUnit u = MakeCertifyUnit(*space, r, 9);
        EXPECT_EQ(u.model_version(), 9);
        seen.insert(seen.end(), u.scenarios().begin(), u.scenarios().end());
      }
      EXPECT_EQ(seen, *space);  // each once, in canonical order
    }
  }
  EXPECT_EQ(EnumerateWholeSpace(DefaultLayout())->size(), 229765u);
  EXPECT_EQ(PlanCertifyUnits(229765, kCertifyUnitSize).size(), 113u);
  EXPECT_TRUE(PlanCertifyUnits(0, 5).empty());
}

TEST(CertifyUnitsTest, TooLargeASpaceIsRefused) {
  std::string big = kSmallLayout;
  big.replace(big.find("rows: 3 cols: 5"), 15, "rows: 7 cols: 8");
  big.replace(big.find("num_obstacles: 2"), 16, "num_obstacles: 8");
  auto b = ParseLayout(big, "big");
  ASSERT_TRUE(b.ok()) << b.status();
  auto s = EnumerateWholeSpace(*b);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.status().message(),
              HasSubstr("752538150 obstacle sets to check (52 candidate "
                        "cells choose 8); certify enumerates at most "
                        "20000000"));
}

// Runs the plan's units as an evaluator worker does (UnitRunner::RunEval,
// one runner, the units in reverse order) and reduces them.
CertifyReport ReduceUnits(const FactoryLayout& l, const Model& model,
                          const std::vector<uint64_t>& masks,
                          const std::vector<int>& optima, int unit_size) {
  std::vector<CertifyRange> plan = PlanCertifyUnits(masks.size(), unit_size);
  CertifyReducer reducer(masks.size(), plan);
  UnitRunner runner;
  const int n = reducer.units();
  for (int k = 0; k < n; ++k) {
    const int unit = n - 1 - k;
    EXPECT_FALSE(reducer.complete());
    auto r = runner.RunEval(
        MakeCertifyUnit(masks, reducer.range(unit), model.version()), model);
    EXPECT_TRUE(r.ok()) << r.status();
    EXPECT_TRUE(reducer.Add(unit, *r).ok());
  }
  EXPECT_TRUE(reducer.complete());
  return reducer.Report(l, masks, optima, 10);
}

// What `scoe certify` computes for the model (client/certify_commands.cc).
CertifyReport InProcessCertify(const FactoryLayout& l, const Model& model,
                               const std::vector<uint64_t>& masks,
                               const std::vector<int>& optima) {
  nn::Network net = MustNet(model, l);
  return BuildReport(l, masks, optima,
                     EvaluateAll(l, net, masks, 2, 500, nullptr), 10);
}

void ExpectSameReport(const CertifyReport& units, const CertifyReport& whole) {
  std::string diff;
  google::protobuf::util::MessageDifferencer d;
  d.ReportDifferencesToString(&diff);
  EXPECT_TRUE(d.Compare(units, whole)) << diff;
  // The comparison means something: failures, some of them loops.
  EXPECT_GT(whole.failed(), 0);
  EXPECT_GT(whole.loop_cuts(), 0);
}

TEST(CertifyUnitsTest, TheReducerGivesScoeCertifysReportOnASmallLayout) {
  const FactoryLayout l = Small();
  auto w = LoadWholeSpace(l, "", 2);
  ASSERT_TRUE(w.ok()) << w.status();
  EXPECT_EQ(w->optima_source, "the planner");
  Model model = BrieflyTrained(l, 500);
  model.set_version(4);
  const CertifyReport whole = InProcessCertify(l, model, w->masks, w->optima);
  EXPECT_GT(whole.successes(), 0);
  for (int size : {1, 5, 48, kCertifyUnitSize}) {
    SCOPED_TRACE(absl::StrCat("units of ", size));
    ExpectSameReport(ReduceUnits(l, model, w->masks, w->optima, size), whole);
  }
}

// The whole default space (229,765 scenarios) for one briefly trained model
// (it succeeds nowhere yet, so success counts are the small layout's test).
// The optima are an input both sides share, so stand-ins do (solving the
// space takes half a minute): every 5th scenario without a plan.
TEST(CertifyUnitsTest, TheReducerGivesScoeCertifysReportOnTheDefaultSpace) {
  const FactoryLayout& l = DefaultLayout();
  auto masks = EnumerateWholeSpace(l);
  ASSERT_TRUE(masks.ok());
  std::vector<int> optima(masks->size());
  for (size_t i = 0; i < optima.size(); ++i)
    optima[i] = i % 5 == 0 ? kNoPlan : 1750 + static_cast<int>(i % 21);
  DqnConfig c = SmallConfig();
  c.mutable_network()->set_conv_layers(2);
  Model model = BrieflyTrained(l, 60, c);
  ExpectSameReport(ReduceUnits(l, model, *masks, optima, kCertifyUnitSize),
                   InProcessCertify(l, model, *masks, optima));
}

TEST(CertifyUnitsTest, TheReducerRefusesBadResultsAndChangesNothing) {
  CertifyReducer reducer(10, PlanCertifyUnits(10, 4));  // 4 + 4 + 2
  ASSERT_EQ(reducer.units(), 3);
  EvalResult two;
  for (int i = 0; i < 2; ++i) {
    EpisodeSummary* e = two.add_outcomes();
    e->set_score(100);
    e->set_success(true);
    e->set_steps(3);
  }
  EXPECT_THAT(reducer.Add(3, two).message(), HasSubstr("not in the plan"));
  EXPECT_THAT(reducer.Add(-1, two).message(), HasSubstr("not in the plan"));
  EXPECT_THAT(reducer.Add(0, two).message(),
              HasSubstr("2 outcomes for 4 scenarios"));
  ASSERT_TRUE(reducer.Add(2, two).ok());
  EXPECT_THAT(reducer.Add(2, two).message(), HasSubstr("already stored"));
  EXPECT_FALSE(reducer.complete());
}

// The optima come from the cache once it holds them; equal either way.
TEST(CertifyUnitsTest, LoadWholeSpaceSolvesOnceThenReadsTheCache) {
  const TempDir tmp("scoe-certify-units-");
  ASSERT_TRUE(tmp.ok()) << tmp.error();
  const FactoryLayout l = Small(12);  // some scenarios without a plan
  auto first = LoadWholeSpace(l, tmp.path(), 1);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_THAT(first->optima_source, HasSubstr("the planner, saved to"));
  auto second = LoadWholeSpace(l, tmp.path(), 1);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_THAT(second->optima_source, HasSubstr("the cache"));
  EXPECT_EQ(second->masks, first->masks);
  EXPECT_EQ(second->optima, first->optima);
  auto solved = SolveAll(l, first->masks, 2, nullptr);
  ASSERT_TRUE(solved.ok());
  EXPECT_EQ(*solved, first->optima);
  EXPECT_GT(std::count(solved->begin(), solved->end(), kNoPlan), 0);
}

}  // namespace
}  // namespace scoe
