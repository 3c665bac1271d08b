// The process's shared scenario indexes (common/domain/scenario_index_cache.h):
// one index per layout content, the same as ScenarioIndex::Build's, shared by
// concurrent callers, kept for the most recent layouts, and the error of a
// space too large to number.
#include "common/domain/scenario_index_cache.h"

#include <gtest/gtest.h>

#include <memory>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/domain/layout.h"
#include "tests/testing/small_layout.h"

namespace scoe {
namespace {

FactoryLayout Small(int max_steps = 30) {
  auto l = ParseLayout(kSmallLayout, "small");
  EXPECT_TRUE(l.ok()) << l.status();
  EXPECT_TRUE(SetMaxSteps(max_steps, &*l).ok());
  return *l;
}

TEST(SharedScenarioIndex, EqualLayoutsShareOneIndexLikeBuildsOwn) {
  std::shared_ptr<const ScenarioIndex> first;
  {
    const FactoryLayout l = Small();  // gone before the index is used
    auto i = SharedScenarioIndex(l);
    ASSERT_TRUE(i.ok()) << i.status();
    first = *i;
  }
  auto again = SharedScenarioIndex(Small());
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->get(), first.get());
  auto built = ScenarioIndex::Build(Small());
  ASSERT_TRUE(built.ok());
  EXPECT_EQ(first->masks(), built->masks());
  EXPECT_EQ(first->count(), 48);
  for (int64_t id = 0; id < first->count(); ++id) {
    EXPECT_EQ(*first->IdOf(*first->MaskOf(id)), id);
  }
  // Another content (max_steps differs): another index.
  auto other = SharedScenarioIndex(Small(12));
  ASSERT_TRUE(other.ok());
  EXPECT_NE(other->get(), first.get());
  EXPECT_EQ((*other)->masks(), first->masks());
}

TEST(SharedScenarioIndex, ConcurrentCallersGetTheSameIndex) {
  const FactoryLayout l = Small(29);
  std::vector<const ScenarioIndex*> seen(8, nullptr);
  std::vector<std::thread> threads;
  for (size_t t = 0; t < seen.size(); ++t) {
    threads.emplace_back([&, t]() {
      auto i = SharedScenarioIndex(l);
      if (i.ok()) seen[t] = i->get();
    });
  }
  for (std::thread& t : threads) t.join();
  ASSERT_NE(seen[0], nullptr);
  for (const ScenarioIndex* p : seen) EXPECT_EQ(p, seen[0]);
}

TEST(SharedScenarioIndex, KeepsTheMostRecentLayoutsAndWhatCallersHold) {
  auto held = SharedScenarioIndex(Small(40));
  ASSERT_TRUE(held.ok());
  const ScenarioIndex* const held_ptr = held->get();
  const ScenarioIndex* recent = nullptr;
  for (int k = 0; k <= kSharedScenarioIndexes; ++k) {
    auto i = SharedScenarioIndex(Small(41 + k));
    ASSERT_TRUE(i.ok());
    if (k == kSharedScenarioIndexes) recent = i->get();
  }
  // Still held here, so still valid; no longer the cache's.
  EXPECT_EQ((*held)->count(), 48);
  auto rebuilt = SharedScenarioIndex(Small(40));
  ASSERT_TRUE(rebuilt.ok());
  EXPECT_NE(rebuilt->get(), held_ptr);
  // Among the most recent: kept.
  auto kept = SharedScenarioIndex(Small(41 + kSharedScenarioIndexes));
  ASSERT_TRUE(kept.ok());
  EXPECT_EQ(kept->get(), recent);
}

TEST(SharedScenarioIndex, ASpaceTooLargeToNumberIsBuildsError) {
  // 8x8, eight obstacles: C(57, 8), over 10^9 obstacle sets.
  auto l = ParseLayout(
      "rows: 8 cols: 8 start { x: 1 y: 1 } num_obstacles: 8\n"
      "workstations { type: 'A' cell { x: 0 y: 0 } }\n"
      "workstations { type: 'B' cell { x: 7 y: 7 } }\n"
      "items { start_workstation: 0 sequence: 'B' }\n",
      "large");
  ASSERT_TRUE(l.ok()) << l.status();
  auto i = SharedScenarioIndex(*l);
  ASSERT_FALSE(i.ok());
  EXPECT_EQ(i.status(), ScenarioIndex::Build(*l).status());
}

}  // namespace
}  // namespace scoe
