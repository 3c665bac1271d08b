// The Lab's HTTP layer in process (server/lab/): the routes, the JSON API
// against the Hub's own answers, 404 / 405, and the token rules (Bearer for
// the API, the login form's HttpOnly SameSite=Strict session cookie, 401
// otherwise); the computed views (population, episode, certify with its
// failure atlas) on a job the test runs to the end as its own worker, and a
// sweep's random partner. The browser test (tests/browser/lab_test.py)
// covers the pages.
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/base/text_proto.h"
#include "common/domain/scenario_index.h"
#include "common/runner/unit_runner.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/json_util.h"
#include "gtest/gtest.h"
#include "proto/lab.pb.h"
#include "server/lab/lab_server.h"
#include "tests/testing/hub_worker.h"
#include "tests/testing/small_layout.h"
#include "tests/testing/temp_dir.h"

namespace scoe::lab {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

constexpr char kTinySpec[] = R"(preset: "quick"
episodes: 12
eval_unit_size: 2
ga { mu: 4 lambda: 4 generations: 1 tournament: 2 }
eval { test_count: 4 snapshot_every: 4 hardest_count: 2 }
)";

class LabTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(tmp_.ok()) << tmp_.error();
    HubOptions o;
    o.data_dir = tmp_.path() + "/data";
    hub_ = std::make_unique<Hub>(o);
    ASSERT_TRUE(hub_->Start().ok());
    v1::SubmitRequest req;
    ASSERT_TRUE(ParseTextProto(kTinySpec, "tiny", req.mutable_spec()).ok());
    req.mutable_spec()->set_name("<b>bold</b>");
    auto r = hub_->Submit(req);
    ASSERT_TRUE(r.ok()) << r.status();
    job_ = r->job_id();
  }
  void TearDown() override { hub_->Shutdown(); }

  std::unique_ptr<LabServer> Lab(const std::string& token) {
    return Lab(token.empty() ? rpc::TokenTable()
                             : rpc::TokenTable::SingleAdmin(token));
  }
  std::unique_ptr<LabServer> Lab(rpc::TokenTable tokens) {
    auto lab = LabServer::Start(hub_.get(), "127.0.0.1:0", std::move(tokens));
    EXPECT_TRUE(lab.ok()) << lab.status();
    EXPECT_GT((*lab)->port(), 0);
    return lab.ok() ? std::move(*lab) : nullptr;
  }
  static LabServer::Request Get(const std::string& path,
                                const std::string& auth = "",
                                const std::string& cookie = "",
                                const std::string& query = "") {
    return {"GET", path, auth, cookie, "", query};
  }

  TempDir tmp_{"scoe-lab-test-", ::testing::TempDir()};
  std::unique_ptr<Hub> hub_;
  std::string job_;
};

TEST_F(LabTest, TheApiSaysWhatTheHubSays) {
  auto lab = Lab("");
  ASSERT_NE(lab, nullptr);
  HttpAnswer a = lab->Handle(Get("/api/v1/jobs/" + job_));
  ASSERT_EQ(a.code, 200) << a.body;
  v1::JobStatus st;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(a.body, &st).ok());
  EXPECT_EQ(st.job_id(), job_);
  EXPECT_EQ(st.name(), "<b>bold</b>");  // JSON, never markup
  EXPECT_EQ(st.total_episodes(), hub_->Get(job_)->total_episodes());

  a = lab->Handle(Get("/api/v1/jobs"));
  v1::ListResponse list;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(a.body, &list).ok());
  ASSERT_EQ(list.jobs_size(), 1);
  EXPECT_EQ(list.jobs(0).job_id(), job_);

  a = lab->Handle(Get("/api/v1/jobs/" + job_ + "/hardest"));
  ASSERT_EQ(a.code, 200) << a.body;
  v1::LabHardest h;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(a.body, &h).ok());
  EXPECT_EQ(h.rows(), 7);
  EXPECT_EQ(h.cols(), 8);
  EXPECT_EQ(lab->Handle(Get("/api/v1/jobs/" + job_ + "/curve")).code, 200);
  EXPECT_EQ(lab->Handle(Get("/api/v1/workers")).body, "{\"workers\":[]}");
  EXPECT_EQ(lab->Handle(Get("/api/v1/sweeps")).code, 200);
}

TEST_F(LabTest, UnknownPathsAre404AndOnlyGetIsAllowed) {
  auto lab = Lab("");
  ASSERT_NE(lab, nullptr);
  HttpAnswer a = lab->Handle(Get("/api/v1/jobs/nope"));
  EXPECT_EQ(a.code, 404);
  EXPECT_THAT(a.body, HasSubstr("\"error\""));
  EXPECT_EQ(lab->Handle(Get("/api/v1/nothing")).code, 404);
  EXPECT_EQ(lab->Handle(Get("/api/v1/jobs/" + job_ + "/x")).code, 404);
  EXPECT_EQ(lab->Handle(Get("/api/v1/sweeps/nope")).code, 404);
  EXPECT_EQ(lab->Handle(Get("/nothing")).code, 404);
  for (const char* m : {"POST", "PUT", "DELETE", "PATCH"}) {
    a = lab->Handle({m, "/api/v1/jobs", "", "", "{}"});
    EXPECT_EQ(a.code, 405) << m;
    EXPECT_THAT(a.headers, HasSubstr("Allow: GET"));
    EXPECT_EQ(lab->Handle({m, "/", "", "", ""}).code, 405) << m;
  }
  // Every page is the shell; the assets are built in.
  for (const std::string& p :
       std::vector<std::string>{"/", "/jobs/" + job_, "/workers", "/sweeps"}) {
    a = lab->Handle(Get(p));
    EXPECT_EQ(a.code, 200) << p;
    EXPECT_THAT(a.body, HasSubstr("/assets/lab.js"));
  }
  a = lab->Handle(Get("/assets/chart.js"));
  EXPECT_EQ(a.code, 200);
  EXPECT_THAT(a.body, HasSubstr("Chart.js v"));
  EXPECT_THAT(a.content_type, StartsWith("application/javascript"));
}

TEST_F(LabTest, WithATokenEverythingNeedsIt) {
  auto lab = Lab("sesame");
  ASSERT_NE(lab, nullptr);
  for (const std::string& p : std::vector<std::string>{
           "/", "/jobs/" + job_, "/workers", "/sweeps", "/assets/lab.js",
           "/api/v1/jobs", "/api/v1/jobs/" + job_ + "/curve"}) {
    EXPECT_EQ(lab->Handle(Get(p)).code, 401) << p;
    EXPECT_EQ(lab->Handle(Get(p, "Bearer wrong")).code, 401) << p;
    EXPECT_EQ(lab->Handle(Get(p, "", "scoe_lab_session=forged")).code, 401)
        << p;
    EXPECT_EQ(lab->Handle(Get(p, "Bearer sesame")).code, 200) << p;
  }
  EXPECT_THAT(lab->Handle(Get("/")).body, HasSubstr("action=\"/login\""));
  EXPECT_THAT(lab->Handle(Get("/api/v1/jobs")).headers,
              HasSubstr("WWW-Authenticate: Bearer"));
  // A POST to the API without the token is 401, with it 405.
  EXPECT_EQ(lab->Handle({"POST", "/api/v1/jobs", "", "", ""}).code, 401);
  EXPECT_EQ(lab->Handle({"POST", "/api/v1/jobs", "Bearer sesame", "", ""}).code,
            405);

  EXPECT_EQ(lab->Handle({"POST", "/login", "", "", "token=wrong"}).code, 401);
  EXPECT_EQ(lab->Handle({"POST", "/login", "", "", "token=sesam"}).code, 401);
  HttpAnswer in = lab->Handle({"POST", "/login", "", "", "token=sesame"});
  ASSERT_EQ(in.code, 303);
  EXPECT_THAT(in.headers, HasSubstr("HttpOnly"));
  EXPECT_THAT(in.headers, HasSubstr("SameSite=Strict"));
  EXPECT_THAT(in.headers, Not(HasSubstr("sesame")));
  const size_t at = in.headers.find("scoe_lab_session=");
  ASSERT_NE(at, std::string::npos);
  const std::string cookie =
      in.headers.substr(at, in.headers.find(';', at) - at);
  EXPECT_EQ(lab->Handle(Get("/workers", "", cookie)).code, 200);
  EXPECT_EQ(lab->Handle(Get("/api/v1/jobs", "", "a=b; " + cookie)).code, 200);
  // Another server process knows none of this one's sessions.
  auto other = Lab("sesame");
  ASSERT_NE(other, nullptr);
  EXPECT_EQ(other->Handle(Get("/workers", "", cookie)).code, 401);
}

// The Lab is for people: admin and viewer tokens get in, a worker token does
// not (neither by Bearer nor by logging in).
TEST_F(LabTest, AdminAndViewerTokensLogInAWorkerTokenDoesNot) {
  auto tokens = rpc::TokenTable::Parse(
      "admin the-admin\nworker the-worker\nviewer the-viewer\n", "tokens");
  ASSERT_TRUE(tokens.ok()) << tokens.status();
  auto lab = Lab(*tokens);
  ASSERT_NE(lab, nullptr);
  for (const std::string& p :
       std::vector<std::string>{"/", "/api/v1/jobs", "/assets/lab.js"}) {
    EXPECT_EQ(lab->Handle(Get(p, "Bearer the-admin")).code, 200) << p;
    EXPECT_EQ(lab->Handle(Get(p, "Bearer the-viewer")).code, 200) << p;
    EXPECT_EQ(lab->Handle(Get(p, "Bearer the-worker")).code, 401) << p;
  }
  EXPECT_EQ(lab->Handle({"POST", "/login", "", "", "token=the-worker"}).code,
            401);
  EXPECT_EQ(lab->Handle({"POST", "/login", "", "", "token=the-viewer"}).code,
            303);
  EXPECT_EQ(lab->Handle({"POST", "/login", "", "", "token=the-admin"}).code,
            303);
}

template <typename M>
M Parse(const HttpAnswer& a) {
  M m;
  EXPECT_EQ(a.code, 200) << a.body;
  EXPECT_TRUE(google::protobuf::util::JsonStringToMessage(a.body, &m).ok())
      << a.body;
  return m;
}

TEST_F(LabTest, PopulationAndEpisodeOfARunningJob) {
  auto lab = Lab("");
  ASSERT_NE(lab, nullptr);
  const auto pop = Parse<v1::LabPopulation>(
      lab->Handle(Get("/api/v1/jobs/" + job_ + "/population")));
  EXPECT_EQ(pop.kind(), "ga");
  EXPECT_EQ(pop.fitness_name(), "fitness");
  EXPECT_EQ(pop.total(), 4);  // ga.mu
  ASSERT_EQ(pop.members_size(), 4);
  const auto index = ScenarioIndex::Build(DefaultLayout());
  ASSERT_TRUE(index.ok());
  for (const v1::LabMember& m : pop.members()) {
    ASSERT_GE(m.id(), 0);
    EXPECT_LT(m.id(), index->count());
    EXPECT_TRUE(m.has_plan());
    EXPECT_EQ(m.regret(), m.optimum() - m.score());
    EXPECT_THAT(m.svg(), StartsWith("<svg"));
  }
  // The episode of the first member: the greedy path and the plan.
  const std::string id = absl::StrCat("scenario=", pop.members(0).id());
  const auto ep = Parse<v1::LabEpisode>(
      lab->Handle(Get("/api/v1/jobs/" + job_ + "/episode", "", "", id)));
  EXPECT_EQ(ep.scenario_id(), pop.members(0).id());
  EXPECT_EQ(ep.text(), pop.members(0).text());
  EXPECT_EQ(ep.greedy().score(), pop.members(0).score());
  EXPECT_EQ(ep.optimum(), pop.members(0).optimum());
  EXPECT_TRUE(ep.plan_found());
  EXPECT_TRUE(ep.plan().success());
  EXPECT_EQ(ep.plan().score(), ep.optimum());
  EXPECT_EQ(ep.plan().cells_size(), ep.plan().actions_size() + 1);
  EXPECT_EQ(ep.greedy().cells_size(), ep.greedy().actions_size() + 1);
  EXPECT_EQ(ep.greedy().cells(0), DefaultLayout().start);
  if (ep.greedy().looped()) EXPECT_GT(ep.greedy().loop_cells_size(), 0);
  // No certification: an answer saying so.
  const auto cert = Parse<v1::LabCertify>(
      lab->Handle(Get("/api/v1/jobs/" + job_ + "/certify")));
  EXPECT_FALSE(cert.certified());
}

TEST_F(LabTest, BadEpisodeQueriesAre400NamingTheRange) {
  auto lab = Lab("");
  ASSERT_NE(lab, nullptr);
  const std::string path = "/api/v1/jobs/" + job_ + "/episode";
  for (const std::string q :
       {"", "scenario=", "scenario=-1", "scenario=229765", "scenario=abc",
        "scenario=1.5", "scenario=99999999999999999999", "other=3"}) {
    const HttpAnswer a = lab->Handle(Get(path, "", "", q));
    EXPECT_EQ(a.code, 400) << q << ": " << a.body;
    EXPECT_THAT(a.body, HasSubstr("0..229764")) << q;
  }
  EXPECT_EQ(lab->Handle(Get(path, "", "", "scenario=229764")).code, 200);
  EXPECT_EQ(lab->Handle(Get(path, "", "", "scenario=%30")).code, 200);  // "0"
  EXPECT_EQ(
      lab->Handle(Get("/api/v1/jobs/nope/episode", "", "", "scenario=0")).code,
      404);
  for (const char* sub : {"population", "certify", "episode"}) {
    EXPECT_EQ(lab->Handle(Get(absl::StrCat("/api/v1/jobs/nope/", sub))).code,
              404)
        << sub;
    for (const char* m : {"POST", "PUT", "DELETE", "PATCH"}) {
      EXPECT_EQ(lab->Handle({m, absl::StrCat("/api/v1/jobs/", job_, "/", sub),
                             "", "", "{}"})
                    .code,
                405)
          << m << " " << sub;
    }
  }
  // The atlas is a page; deeper paths are not.
  EXPECT_EQ(lab->Handle(Get("/jobs/" + job_ + "/atlas")).code, 200);
  EXPECT_EQ(lab->Handle(Get("/jobs/" + job_ + "/atlas/x")).code, 404);
  EXPECT_EQ(lab->Handle(Get("/jobs//atlas")).code, 404);
}

TEST_F(LabTest, TheNewViewsNeedTheToken) {
  auto lab = Lab("sesame");
  ASSERT_NE(lab, nullptr);
  for (const std::string& p : std::vector<std::string>{
           "/jobs/" + job_ + "/atlas", "/api/v1/jobs/" + job_ + "/population",
           "/api/v1/jobs/" + job_ + "/certify",
           "/api/v1/jobs/" + job_ + "/episode"}) {
    EXPECT_EQ(lab->Handle(Get(p, "", "", "scenario=0")).code, 401) << p;
    EXPECT_EQ(lab->Handle(Get(p, "Bearer sesame", "", "scenario=0")).code, 200)
        << p;
  }
}

TEST_F(LabTest, ASweepPairsAJobWithItsRandomPartner) {
  auto lab = Lab("");
  ASSERT_NE(lab, nullptr);
  v1::SubmitSweepRequest req;
  ASSERT_TRUE(ParseTextProto(absl::StrCat("name: 'pair' base { ", kTinySpec,
                                          " } axes { field: 'mode' values: "
                                          "['scoe', 'random'] } axes { field: "
                                          "'seed' values: ['1', '2'] }"),
                             "sweep", req.mutable_sweep())
                  .ok());
  auto r = hub_->SubmitSweep(req);
  ASSERT_TRUE(r.ok()) << r.status();
  auto sweep = hub_->GetSweep(r->sweep_id());
  ASSERT_TRUE(sweep.ok());
  const SweepRecord& rec = sweep->sweep();
  ASSERT_EQ(rec.jobs_size(), 4);  // scoe 1, scoe 2, random 1, random 2
  for (int k = 0; k < 2; ++k) {
    const auto c = Parse<v1::LabCurve>(
        lab->Handle(Get("/api/v1/jobs/" + rec.jobs(k).job_id() + "/curve")));
    EXPECT_EQ(c.partner_job_id(), rec.jobs(k + 2).job_id()) << k;
    EXPECT_EQ(c.partner_label(), rec.jobs(k + 2).label());
    const auto back = Parse<v1::LabCurve>(lab->Handle(
        Get("/api/v1/jobs/" + rec.jobs(k + 2).job_id() + "/curve")));
    EXPECT_EQ(back.partner_job_id(), "");  // the random one has none
  }
  // A job outside any sweep has no partner.
  EXPECT_EQ(
      Parse<v1::LabCurve>(lab->Handle(Get("/api/v1/jobs/" + job_ + "/curve")))
          .partner_job_id(),
      "");
}

// A job on the small layout (48 scenarios) that certifies at every snapshot,
// run to the end by the test as its learner and evaluator.
constexpr char kCertifySpec[] = R"(seed: 3 episodes: 8 eval_unit_size: 6
ga { mu: 4 generations: 1 tournament: 2 }
eval { snapshot_every: 4 test_count: 10 hardest_count: 3 certify_every: 4
       certify_unit_size: 16 }
dqn { network { conv_layers: 1 filters: 8 padding: 'same' dense_units: 16 }
      replay_capacity: 2000 warmup: 20 train_every: 1 learning_rate: 0.01
      batch_size: 8 target_sync: 50 }
)";

TEST_F(LabTest, ACertifiedJobHasItsAtlas) {
  auto lab = Lab("");
  ASSERT_NE(lab, nullptr);
  setenv("XDG_CACHE_HOME", (tmp_.path() + "/cache").c_str(), 1);
  v1::SubmitRequest sub;
  ASSERT_TRUE(ParseTextProto(
                  absl::StrCat(kCertifySpec, "layout { ", kSmallLayout, " }"),
                  "certify spec", sub.mutable_spec())
                  .ok());
  auto s = hub_->Submit(sub);
  ASSERT_TRUE(s.ok()) << s.status();
  const std::string job = s->job_id();
  ASSERT_TRUE(hub_->Cancel(job_).ok());  // only this job gets units
  std::vector<std::string> workers;
  for (const v1::Role role : {v1::ROLE_LEARNER, v1::ROLE_EVALUATOR}) {
    v1::RegisterRequest reg;
    reg.set_role(role);
    reg.set_name("test");
    auto w = hub_->Register(reg, "test");
    ASSERT_TRUE(w.ok()) << w.status();
    workers.push_back(w->worker_id());
  }
  UnitRunner runner;
  for (int k = 0; k < 2000 && hub_->Get(job)->state() == v1::JOB_STATE_RUNNING;
       ++k) {
    const std::string& worker = workers[k % 2];
    v1::LeaseUnitRequest lr;
    lr.set_worker_id(worker);
    lr.set_wait_ms(0);
    auto lease = hub_->LeaseUnit(lr);
    ASSERT_TRUE(lease.ok()) << lease.status();
    if (!lease->has_unit()) continue;
    auto done = testing::RunAndComplete(*hub_, runner, worker, *lease);
    ASSERT_TRUE(done.ok()) << done.status();
  }
  ASSERT_EQ(hub_->Get(job)->state(), v1::JOB_STATE_SUCCEEDED);
  const auto cert = Parse<v1::LabCertify>(
      lab->Handle(Get("/api/v1/jobs/" + job + "/certify")));
  ASSERT_TRUE(cert.certified());
  const CertifyReport& r = cert.report();
  EXPECT_EQ(r.scenarios(), 48);
  EXPECT_EQ(r.model_episodes(), 8);
  const auto curve =
      Parse<v1::LabCurve>(lab->Handle(Get("/api/v1/jobs/" + job + "/curve")));
  ASSERT_GT(curve.points_size(), 0);
  EXPECT_EQ(r.failed(),
            curve.points(curve.points_size() - 1).whole_space_failed());
  EXPECT_EQ(r.atlas().failed(), r.failed());
  EXPECT_EQ(r.atlas().obstacle_counts_size(), 15);
  EXPECT_EQ(cert.svgs_size(), r.atlas().worst_size());
  EXPECT_THAT(cert.blank_svg(), HasSubstr("data-rows=\"3\""));
  // A finished job still answers episodes, with its final model.
  const auto ep = Parse<v1::LabEpisode>(lab->Handle(
      Get("/api/v1/jobs/" + job + "/episode", "", "", "scenario=47")));
  EXPECT_EQ(ep.model_version(), hub_->Get(job)->model_version());
  EXPECT_EQ(lab->Handle(Get("/api/v1/jobs/" + job + "/episode", "", "",
                            "scenario=48"))
                .code,
            400);
  const auto pop = Parse<v1::LabPopulation>(
      lab->Handle(Get("/api/v1/jobs/" + job + "/population")));
  EXPECT_EQ(pop.members_size(), 4);
  for (const v1::LabMember& m : pop.members()) {
    EXPECT_GE(m.id(), 0);
    EXPECT_LT(m.id(), 48);
  }
}

}  // namespace
}  // namespace scoe::lab
