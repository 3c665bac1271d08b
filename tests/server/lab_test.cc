// The Lab's HTTP layer in process (server/lab/): the routes, the JSON API
// against the Hub's own answers, 404 / 405, and the token rules (Bearer for
// the API, the login form's HttpOnly SameSite=Strict session cookie, 401
// otherwise). The browser test (tests/browser/lab_test.py) covers the pages.
#include <memory>
#include <string>
#include <vector>

#include "common/base/text_proto.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/json_util.h"
#include "gtest/gtest.h"
#include "proto/lab.pb.h"
#include "server/lab/lab_server.h"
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
                                const std::string& cookie = "") {
    return {"GET", path, auth, cookie, ""};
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

}  // namespace
}  // namespace scoe::lab
