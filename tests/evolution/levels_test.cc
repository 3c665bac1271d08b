// The levels interface (common/evolution/levels.h) on the factory: one
// conformance test any implementation must pass (draws valid, edits and
// children valid or refused, a metric, ids that invert the enumeration),
// run on the default and the small layout, and the registry of curricula.
#include "common/evolution/levels.h"

#include <set>
#include <vector>

#include "common/evolution/curriculum.h"
#include "common/evolution/factory_levels.h"
#include "common/evolution/job_spec.h"
#include "gmock/gmock.h"
#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"
#include "tests/testing/small_layout.h"

namespace scoe {
namespace {

void ExpectConformance(const Levels& levels, int64_t count) {
  Rng rng = Rng::Derive(1, "levels-test");
  std::vector<uint64_t> drawn;
  for (int i = 0; i < 200; ++i) {
    const uint64_t a = levels.Sample(rng);
    ASSERT_TRUE(levels.IsValid(a)) << levels.Format(a);
    drawn.push_back(a);
    const uint64_t edited = levels.Mutate(a, 3, rng);
    EXPECT_TRUE(levels.IsValid(edited)) << levels.Format(edited);
    const uint64_t b = levels.Sample(rng);
    if (auto child = levels.Crossover(a, b, rng); child.has_value()) {
      EXPECT_TRUE(levels.IsValid(*child)) << levels.Format(*child);
    }
    EXPECT_EQ(levels.Distance(a, a), 0);
    EXPECT_EQ(levels.Distance(a, b), levels.Distance(b, a));
    EXPECT_EQ(levels.Distance(a, b) == 0, a == b);
    EXPECT_LE(levels.Distance(a, edited),
              levels.Distance(a, b) + levels.Distance(b, edited));
  }
  ASSERT_TRUE(levels.enumerable());
  auto all = levels.Enumerate();
  ASSERT_TRUE(all.ok()) << all.status();
  EXPECT_EQ(static_cast<int64_t>(all->size()), count);
  EXPECT_EQ(*levels.Count(), count);
  for (uint64_t m : drawn) {
    auto id = levels.Id(m);
    ASSERT_TRUE(id.ok()) << id.status();
    EXPECT_EQ((*all)[*id], m);
  }
  // Levels are canonical keys: the enumeration holds each once.
  EXPECT_EQ(std::set<uint64_t>(all->begin(), all->end()).size(), all->size());
}

TEST(LevelsTest, TheFactoryConformsOnTheDefaultLayout) {
  GaConfig ga;
  ASSERT_TRUE(google::protobuf::TextFormat::ParseFromString(
      "mu: 4 lambda: 4 tournament: 2 mutation_rate: 0.5", &ga));
  const FactoryLevels levels(DefaultLayout(), ga);
  ExpectConformance(levels, 229765);
  EXPECT_FALSE(levels.IsValid(0));
  EXPECT_FALSE(levels.Id(0).ok());
}

TEST(LevelsTest, TheFactoryConformsOnTheSmallLayout) {
  JobSpec spec;
  ASSERT_TRUE(google::protobuf::TextFormat::ParseFromString(
      absl::StrCat("layout { ", kSmallLayout, " }"), &spec));
  auto resolved = ResolveJobSpec(spec);
  ASSERT_TRUE(resolved.ok()) << resolved.status();
  auto layout = LayoutFromProto(resolved->layout());
  ASSERT_TRUE(layout.ok()) << layout.status();
  const FactoryLevels levels(*layout, resolved->ga());
  ExpectConformance(levels, 48);
}

TEST(CurriculumRegistryTest, EverySpecNamesARegisteredCurriculum) {
  EXPECT_THAT(CurriculumNames(),
              ::testing::UnorderedElementsAre("ga", "random", "plr", "accel",
                                              "sfl", "counterexample"));
  for (const char* text : {"mode: 'scoe'", "mode: 'random'",
                           "mode: 'scoe' curriculum { kind: "
                           "'plr' }",
                           "mode: 'scoe' curriculum { kind: 'accel' }",
                           "mode: 'scoe' curriculum { kind: 'sfl' }",
                           "mode: 'scoe' curriculum { kind: "
                           "'counterexample' }"}) {
    JobSpec s;
    ASSERT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &s));
    auto resolved = ResolveJobSpec(s);
    ASSERT_TRUE(resolved.ok()) << resolved.status();
    auto c = MakeCurriculum(*resolved);
    ASSERT_TRUE(c.ok()) << text << ": " << c.status();
  }
  JobSpec unknown;
  unknown.set_mode("scoe");
  unknown.mutable_curriculum()->set_kind("paired");
  auto c = MakeCurriculum(unknown);
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(c.status().message()),
              ::testing::HasSubstr("'paired' is not registered (registered: "
                                   "ga, random, plr, accel, sfl, "
                                   "counterexample)"));
}

}  // namespace
}  // namespace scoe

namespace scoe {
namespace {

TEST(CurriculumRegistryTest, KindsResolveThroughTheirCurriculum) {
  for (const char* kind : {"", "ga", "plr", "accel", "sfl", "counterexample"}) {
    Curriculum c;
    c.set_kind(kind);
    EXPECT_TRUE(ResolveCurriculumSpec("scoe", &c).ok()) << kind;
  }
  Curriculum plr;
  plr.set_kind("plr");
  ASSERT_TRUE(ResolveCurriculumSpec("scoe", &plr).ok());
  EXPECT_EQ(plr.buffer_size(), 500);
  EXPECT_EQ(plr.score(), "pvl");
  // "random" is a mode, not a kind.
  for (const char* bad : {"random", "paired"}) {
    Curriculum c;
    c.set_kind(bad);
    const absl::Status s = ResolveCurriculumSpec("scoe", &c);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(
        std::string(s.message()),
        ::testing::HasSubstr(absl::StrCat("curriculum.kind: '", bad,
                                          "' (allowed: ga, plr, accel, sfl, "
                                          "counterexample)")));
  }
  Curriculum in_random;
  in_random.set_kind("sfl");
  EXPECT_THAT(
      std::string(ResolveCurriculumSpec("random", &in_random).message()),
      ::testing::HasSubstr("needs mode scoe"));
}

}  // namespace
}  // namespace scoe
