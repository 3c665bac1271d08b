// The lease table alone (server/lease_table.h): registration and its checks,
// who counts as connected, issuing, extending, releasing and expiring
// leases (on the table's clock), and the workers as the Lab lists them.
#include "server/lease_table.h"

#include <string>
#include <vector>

#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/fake_clock.h"

namespace scoe {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::StartsWith;
using ::testing::UnorderedElementsAre;

v1::RegisterRequest Req(v1::Role role, const std::string& numerics) {
  v1::RegisterRequest req;
  req.set_role(role);
  req.set_name("w");
  req.set_numerics_fingerprint(numerics);
  return req;
}

std::string MustRegister(LeaseTable& t, v1::Role role,
                         const std::string& numerics) {
  absl::StatusOr<std::string> id = t.Register(Req(role, numerics), "test");
  EXPECT_TRUE(id.ok()) << id.status();
  return id.ok() ? *id : "";
}

TEST(LeaseTable, RegisterChecksTheRequestAndHandsOutDistinctIds) {
  LeaseTable t(absl::Seconds(30));
  EXPECT_EQ(t.Register(Req(v1::ROLE_UNSPECIFIED, ""), "p").status().code(),
            absl::StatusCode::kInvalidArgument);
  v1::RegisterRequest long_name = Req(v1::ROLE_LEARNER, "");
  long_name.set_name(std::string(257, 'x'));
  EXPECT_THAT(t.Register(long_name, "p").status().message(),
              HasSubstr("name is 257 bytes (at most 256)"));
  EXPECT_FALSE(
      t.Register(Req(v1::ROLE_LEARNER, std::string(257, 'f')), "p").ok());
  const std::string a = MustRegister(t, v1::ROLE_LEARNER, "avx2");
  const std::string b = MustRegister(t, v1::ROLE_EVALUATOR, "");
  EXPECT_THAT(a, StartsWith("w1-"));
  EXPECT_THAT(b, StartsWith("w2-"));
  // The same incarnation suffix within one table.
  EXPECT_EQ(a.substr(2), b.substr(2));
  ASSERT_TRUE(t.Find(a).has_value());
  EXPECT_EQ(t.Find(a)->role, v1::ROLE_LEARNER);
  EXPECT_EQ(t.Find(a)->numerics, "avx2");
  EXPECT_FALSE(t.Find("w9-nobody").has_value());
}

TEST(LeaseTable, AWorkerIsConnectedForALeasePeriodAndTenSeconds) {
  LeaseTable t(absl::Seconds(30));
  const std::string l = MustRegister(t, v1::ROLE_LEARNER, "avx2");
  MustRegister(t, v1::ROLE_LEARNER, "");
  MustRegister(t, v1::ROLE_EVALUATOR, "avx2");
  const absl::Time now = absl::Now();
  EXPECT_EQ(t.Connected(v1::ROLE_LEARNER, now), 2);
  EXPECT_EQ(t.Connected(v1::ROLE_EVALUATOR, now), 1);
  EXPECT_THAT(t.ConnectedLearnerNumerics(now),
              UnorderedElementsAre("avx2", ""));
  const absl::Time later = now + absl::Seconds(41);
  EXPECT_EQ(t.Connected(v1::ROLE_LEARNER, later), 0);
  EXPECT_THAT(t.ConnectedLearnerNumerics(later), IsEmpty());
  t.Seen(l, later);
  EXPECT_EQ(t.Connected(v1::ROLE_LEARNER, later), 1);
  EXPECT_THAT(t.ConnectedLearnerNumerics(later), ElementsAre("avx2"));
}

TEST(LeaseTable, ARefusalIsFirstOncePerWorker) {
  LeaseTable t(absl::Seconds(30));
  const std::string a = MustRegister(t, v1::ROLE_EVALUATOR, "x");
  const std::string b = MustRegister(t, v1::ROLE_EVALUATOR, "x");
  EXPECT_TRUE(t.FirstRefusal(a, "why"));
  EXPECT_FALSE(t.FirstRefusal(a, "why"));
  EXPECT_TRUE(t.FirstRefusal(a, "another"));
  EXPECT_TRUE(t.FirstRefusal(b, "why"));
  EXPECT_FALSE(t.FirstRefusal("w9-nobody", "why"));
}

TEST(LeaseTable, ExtendTellsANeverIssuedLeaseFromAFinishedOne) {
  LeaseTable t(absl::Seconds(30));
  const std::string w = MustRegister(t, v1::ROLE_EVALUATOR, "");
  const int64_t first = t.Issue("j1", 10, w);
  const int64_t second = t.Issue("j1", 11, w);
  EXPECT_EQ(first, 1);
  EXPECT_EQ(second, 2);
  EXPECT_TRUE(t.Extend(w, first).ok());
  t.Release(first);
  absl::Status done = t.Extend(w, first);
  EXPECT_EQ(done.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(done.message(), "lease 1 has expired or its unit is done");
  absl::Status never = t.Extend(w, 3);
  EXPECT_EQ(never.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(never.message(), "lease 3 was never issued");
  EXPECT_EQ(t.Extend(w, 0).code(), absl::StatusCode::kNotFound);
}

TEST(LeaseTable, TakeExpiredRemovesOnlyLeasesPastTheirDeadlineInIdOrder) {
  LeaseTable t(absl::Seconds(30));
  const std::string w = MustRegister(t, v1::ROLE_EVALUATOR, "");
  const int64_t a = t.Issue("j1", 10, w);
  const int64_t b = t.Issue("j2", 20, w);
  EXPECT_THAT(t.TakeExpired(absl::Now()), IsEmpty());
  const auto expired = t.TakeExpired(absl::Now() + absl::Seconds(31));
  ASSERT_EQ(expired.size(), 2u);
  EXPECT_EQ(expired[0].first, a);
  EXPECT_EQ(expired[0].second.job_id, "j1");
  EXPECT_EQ(expired[0].second.unit_id, 10);
  EXPECT_EQ(expired[0].second.worker_id, w);
  EXPECT_EQ(expired[1].first, b);
  EXPECT_EQ(expired[1].second.job_id, "j2");
  // Taken means gone.
  EXPECT_THAT(t.TakeExpired(absl::Now() + absl::Seconds(31)), IsEmpty());
  EXPECT_EQ(t.Extend(w, a).code(), absl::StatusCode::kFailedPrecondition);
}

TEST(LeaseTable, AnExtendedLeaseOutlivesItsFirstDeadline) {
  FakeClock clock;
  LeaseTable t(absl::Seconds(1), &clock);
  const std::string w = MustRegister(t, v1::ROLE_EVALUATOR, "");
  const int64_t id = t.Issue("j1", 10, w);
  const absl::Time first_deadline = clock.Now() + absl::Seconds(1);
  clock.Advance(absl::Milliseconds(20));
  ASSERT_TRUE(t.Extend(w, id).ok());
  EXPECT_THAT(t.TakeExpired(first_deadline), IsEmpty());
  EXPECT_THAT(t.TakeExpired(first_deadline + absl::Milliseconds(19)),
              IsEmpty());
  EXPECT_EQ(t.TakeExpired(first_deadline + absl::Milliseconds(20)).size(), 1u);
}

// Issue, Extend and Register read the table's clock, not the system's.
TEST(LeaseTable, DeadlinesAndLastCallsComeFromTheTablesClock) {
  FakeClock clock;
  LeaseTable t(absl::Seconds(30), &clock);
  const std::string w = MustRegister(t, v1::ROLE_LEARNER, "");
  t.Issue("j1", 10, w);
  clock.Advance(absl::Seconds(29));
  EXPECT_THAT(t.TakeExpired(clock.Now()), IsEmpty());
  EXPECT_EQ(t.Connected(v1::ROLE_LEARNER, clock.Now()), 1);
  EXPECT_EQ(t.Workers(clock.Now())[0].since_seen, absl::Seconds(29));
  clock.Advance(absl::Seconds(1));
  EXPECT_EQ(t.TakeExpired(clock.Now()).size(), 1u);
  clock.Advance(absl::Seconds(10));
  EXPECT_EQ(t.Connected(v1::ROLE_LEARNER, clock.Now()), 1);
  clock.Advance(absl::Nanoseconds(1));
  EXPECT_EQ(t.Connected(v1::ROLE_LEARNER, clock.Now()), 0);
}

TEST(LeaseTable, DropJobForgetsThatJobsLeasesOnly) {
  LeaseTable t(absl::Seconds(30));
  const std::string w = MustRegister(t, v1::ROLE_EVALUATOR, "");
  const int64_t a = t.Issue("j1", 10, w);
  const int64_t b = t.Issue("j2", 10, w);
  const int64_t c = t.Issue("j1", 11, w);
  t.DropJob("j1");
  EXPECT_FALSE(t.Extend(w, a).ok());
  EXPECT_TRUE(t.Extend(w, b).ok());
  EXPECT_FALSE(t.Extend(w, c).ok());
}

// Workers(): what the Lab's /api/v1/workers shows.
TEST(LeaseTable, WorkersListsEveryWorkerWithItsLeasesAndLastCall) {
  LeaseTable t(absl::Seconds(30));
  const std::string l = MustRegister(t, v1::ROLE_LEARNER, "avx2");
  const std::string e = MustRegister(t, v1::ROLE_EVALUATOR, "");
  const absl::Time now = absl::Now();
  t.Seen(l, now - absl::Seconds(100));  // gone
  t.Seen(e, now - absl::Seconds(2));
  t.Issue("j1", 1, e);
  t.Issue("j1", 2, e);
  const int64_t done = t.Issue("j2", 3, l);
  t.Release(done);
  const std::vector<LeaseTable::WorkerView> ws = t.Workers(now);
  ASSERT_EQ(ws.size(), 2u);
  EXPECT_EQ(ws[0].worker_id, l);
  EXPECT_EQ(ws[0].info.role, v1::ROLE_LEARNER);
  EXPECT_EQ(ws[0].info.numerics, "avx2");
  EXPECT_EQ(ws[0].leases_held, 0);
  EXPECT_FALSE(ws[0].connected);
  EXPECT_EQ(ws[0].since_seen, absl::Seconds(100));
  EXPECT_EQ(ws[1].worker_id, e);
  EXPECT_EQ(ws[1].leases_held, 2);
  EXPECT_TRUE(ws[1].connected);
  EXPECT_EQ(ws[1].since_seen, absl::Seconds(2));
}

}  // namespace
}  // namespace scoe
