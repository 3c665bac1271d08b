// Multi-process tests of scoe-server + scoe-worker + the scoe CLI: real
// processes and sockets on loopback, a tiny job (seconds). The in-process
// `scoe run` of the same spec is the reference every distributed run must
// reproduce exactly (curve scores, hardest scenarios, model parameters),
// whatever the number of evaluators and whatever dies on the way.
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/descriptor.pb.h"
#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/io/zero_copy_stream_impl_lite.h"
#include "google/protobuf/unknown_field_set.h"
#include "grpcpp/generic/generic_stub.h"
#include "gtest/gtest.h"
#include "proto/health.grpc.pb.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/transport.h"
#include "tests/integration/harness.h"

namespace scoe {
namespace {

using it::Bin;
using it::FreePort;
using it::kTinySpec;
using it::Slurp;
using std::chrono::milliseconds;
using std::chrono::steady_clock;

// kTinySpec beyond the paper: regret fitness, a mixed curriculum on
// half-population rounds, clearing by distance.
constexpr char kVariantSpec[] = R"(preset: "quick"
episodes: 40
ga { mu: 10 generations: 3 tournament: 5 fitness: "regret" min_distance: 4 }
curriculum { replay_fraction: 0.5 population_share: 0.5 }
eval { test_count: 50 snapshot_every: 20 hardest_count: 5 }
eval_unit_size: 10
)";

class Distributed : public it::ProcessTest {
 protected:
  void SetUp() override {
    it::ProcessTest::SetUp();
    if (HasFatalFailure()) return;
    spec_ = dir_ + "/tiny.textproto";
    std::ofstream(spec_) << kTinySpec;
    // The reference: the same spec run in-process.
    ASSERT_EQ(Cli({"run", "--config", spec_, "--seed", "7", "--threads", "1",
                   "--out", dir_ + "/reference"}),
              0);
  }
  std::string Submit() {
    return CliLastLine(Remote({"submit", "--config", spec_, "--seed", "7"}));
  }
  // Watches to the end, fetches the results and compares with the reference.
  // A server, a learner and an evaluator; submits spec_ and kills the server
  // once the job has trained 20 episodes, then starts it again (`*server`).
  // Returns the job id, or "" (with a test failure) if it finished first.
  std::string SubmitAndRestartServerMidJob(pid_t* server) {
    *server = StartServer(FreePort());
    StartWorker("learner");
    StartWorker("evaluator");
    const std::string job = Submit();
    WaitUntil(job, [](const v1::JobStatus& s) {
      return s.episodes() >= 20 || s.state() != 1;
    });
    if (Status(job).state() != v1::JOB_STATE_RUNNING) {
      ADD_FAILURE() << "job finished before the kill";
      return "";
    }
    Kill(*server);
    *server = StartServer(port_);
    return job;
  }

  void ExpectSameAsReference(const std::string& job,
                             const std::string& ref_name = "reference") {
    std::string out;
    ASSERT_EQ(Cli(Remote({"watch", job}), &out), 0) << out;
    const std::string res =
        absl::StrCat(dir_, "/results-", job, "-", ++fetches_);
    ASSERT_EQ(Cli(Remote({"results", job, "--out", res}), &out), 0) << out;
    it::ExpectSameResults(res, dir_ + "/" + ref_name);
  }

  // Writes a throwaway CA (ca.pem), a server certificate it signed for
  // 127.0.0.1/localhost (server.pem, server.key) and a client certificate
  // (client.pem, client.key) into dir_, with the openssl command line.
  void MakeCerts() {
    const std::string d = dir_;
    std::ofstream(d + "/server.ext")
        << "subjectAltName=IP:127.0.0.1,DNS:localhost\n"
        << "extendedKeyUsage=serverAuth\n";
    std::ofstream(d + "/client.ext") << "extendedKeyUsage=clientAuth\n";
    const std::string cmd = absl::StrCat(
        "{ set -e; cd ", d,
        "; openssl req -x509 -newkey rsa:2048 -nodes -days 1"
        " -subj /CN=scoe-test-ca -keyout ca.key -out ca.pem",
        "; for n in server client; do"
        " openssl req -newkey rsa:2048 -nodes -subj /CN=localhost"
        " -keyout $n.key -out $n.csr;"
        " openssl x509 -req -in $n.csr -CA ca.pem -CAkey ca.key"
        " -CAcreateserial -days 1 -extfile $n.ext -out $n.pem; done",
        "; } > ", d, "/openssl.log 2>&1");
    ASSERT_EQ(std::system(cmd.c_str()), 0)
        << "openssl failed (is it installed?): " << Slurp(d + "/openssl.log");
  }
  // An in-test JobService stub on addr_ with these channel credentials.
  std::unique_ptr<v1::JobService::Stub> StubWith(
      std::shared_ptr<grpc::ChannelCredentials> creds) {
    return v1::JobService::NewStub(grpc::CreateChannel(addr_, creds));
  }
  grpc::StatusCode ListCode(v1::JobService::Stub* stub) {
    auto ctx = rpc::MakeContext("", absl::Seconds(5));
    v1::ListResponse list;
    return stub->List(ctx.get(), v1::ListRequest(), &list).error_code();
  }

  std::string spec_;
  int fetches_ = 0;
};

TEST_F(Distributed, OneAndThreeEvaluatorsGiveTheReferenceResult) {
  StartServer(0);
  StartWorker("learner");
  pid_t e1 = StartWorker("evaluator");
  ExpectSameAsReference(Submit());
  StartWorker("evaluator");
  StartWorker("evaluator");
  const std::string job = Submit();
  ExpectSameAsReference(job);
  (void)e1;
}

// The audit (eval.audit_every) over the evaluators: its rows are those of
// the in-process run, and the job trains as the reference without it.
TEST_F(Distributed, AnAuditedJobOnTwoEvaluatorsIsTheReferenceAndAuditsAlike) {
  // kTinySpec with the audit at 0, 20 and 40 over a sample of 50 draws.
  std::string text = kTinySpec;
  const std::string eval = "hardest_count: 5 }";
  ASSERT_NE(text.find(eval), std::string::npos);
  text.replace(text.find(eval), eval.size(),
               "hardest_count: 5 audit_every: 20 audit_sample: 50 }");
  const std::string spec = dir_ + "/audited.textproto";
  std::ofstream(spec) << text;
  const std::string audited = dir_ + "/audited";
  ASSERT_EQ(Cli({"run", "--config", spec, "--seed", "7", "--threads", "1",
                 "--out", audited}),
            0);
  it::ExpectSameResults(audited, dir_ + "/reference");
  const std::string audit = Slurp(audited + "/audit.csv");
  // Three audits (0, 20, 40) of the population and the sample, three scores.
  EXPECT_EQ(std::count(audit.begin(), audit.end(), '\n'), 1 + 3 * 2 * 3)
      << audit;
  StartServer(0);
  StartWorker("learner");
  StartWorker("evaluator");
  StartWorker("evaluator");
  const std::string job =
      CliLastLine(Remote({"submit", "--config", spec, "--seed", "7"}));
  ExpectSameAsReference(job);
  EXPECT_EQ(Slurp(absl::StrCat(dir_, "/results-", job, "-1/audit.csv")), audit);
}

TEST_F(Distributed, TwoJobsShareOneWorkerPool) {
  ASSERT_EQ(Cli({"run", "--config", spec_, "--seed", "8", "--threads", "1",
                 "--out", dir_ + "/reference8"}),
            0);
  StartServer(0);
  StartWorker("learner");
  StartWorker("evaluator");
  const std::string a = Submit();
  std::string out;
  ASSERT_EQ(Cli({"submit", "--server", addr_, "--config", spec_, "--seed", "8"},
                &out),
            0);
  std::vector<std::string> lines = absl::StrSplit(out, '\n', absl::SkipEmpty());
  const std::string b = lines.back();
  ExpectSameAsReference(a);
  ExpectSameAsReference(b, "reference8");
}

TEST_F(Distributed, KilledWorkersLoseNothing) {
  StartServer(0);
  pid_t learner = StartWorker("learner");
  pid_t evaluator = StartWorker("evaluator");
  const std::string job = Submit();
  // The learner is mid-unit once the training unit is leased.
  WaitUntil(job, [](const v1::JobStatus& s) {
    return s.phase() == "train" && s.units_leased() > 0;
  });
  Kill(learner);
  Kill(evaluator);
  StartWorker("learner");
  // Evaluation units in flight when the evaluator dies: kill the next one
  // mid-job too.
  pid_t e2 = StartWorker("evaluator");
  WaitUntil(job, [](const v1::JobStatus& s) {
    return s.episodes() >= 20 || s.state() != 1;
  });
  Kill(e2);
  StartWorker("evaluator");
  ExpectSameAsReference(job);
  EXPECT_GE(Status(job).leases_expired(), 1);
}

TEST_F(Distributed, ServerRestartResumesTheJob) {
  pid_t server = -1;
  const std::string job = SubmitAndRestartServerMidJob(&server);
  ASSERT_FALSE(job.empty());
  ExpectSameAsReference(job);
  EXPECT_EQ(Status(job).restarts(), 1);
  // Finished jobs keep their results across a further restart.
  Kill(server);
  StartServer(port_);
  EXPECT_EQ(Status(job).state(), v1::JOB_STATE_SUCCEEDED);
  std::string out;
  EXPECT_EQ(
      Cli({"results", job, "--server", addr_, "--out", dir_ + "/again"}, &out),
      0)
      << out;
  EXPECT_EQ(Slurp(dir_ + "/again/model.pb"),
            Slurp(dir_ + "/reference/model.pb"));
}

// With checkpoints far apart (the job's first one is the only one before
// the kill), the server killed mid-job replays its result log after the
// restart: the results it had acknowledged are not issued again, and the job
// still ends byte-identical to `scoe run`.
TEST_F(Distributed, ServerRestartReplaysTheResultLogAfterTheCheckpoint) {
  const std::vector<std::string> rare = {"--checkpoint-seconds", "86400",
                                         "--checkpoint-units", "100000000"};
  pid_t server = StartServer(FreePort(), rare);
  StartWorker("learner");
  StartWorker("evaluator");
  const std::string job = Submit();
  WaitUntil(job, [](const v1::JobStatus& s) {
    return s.episodes() >= 20 || s.state() != 1;
  });
  ASSERT_EQ(Status(job).state(), v1::JOB_STATE_RUNNING)
      << "job finished before the kill";
  Kill(server);
  server = StartServer(port_, rare);
  ExpectSameAsReference(job);
  EXPECT_EQ(Status(job).restarts(), 1);
  const std::string log = Slurp(dir_ + "/server.log");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      log, m,
      std::regex("job " + job +
                 ": resumed from checkpoint and ([0-9]+) logged results")))
      << log;
  EXPECT_GT(std::stoi(m[1]), 0) << log;
}

// The server checkpoints the curriculum's coin stream, replay position and
// rounds, and solves the regret fitness's optima again after the restart.
TEST_F(Distributed, ServerRestartResumesAVariantJob) {
  std::ofstream(spec_, std::ios::trunc) << kVariantSpec;
  ASSERT_EQ(Cli({"run", "--config", spec_, "--seed", "7", "--threads", "1",
                 "--out", dir_ + "/variant"}),
            0);
  pid_t server = -1;
  const std::string job = SubmitAndRestartServerMidJob(&server);
  ASSERT_FALSE(job.empty());
  ExpectSameAsReference(job, "variant");
  EXPECT_EQ(Status(job).restarts(), 1);
  const std::string res = absl::StrCat(dir_, "/results-", job, "-1");
  const std::string rounds = Slurp(res + "/rounds.csv");
  EXPECT_EQ(rounds, Slurp(dir_ + "/variant/rounds.csv"));
  EXPECT_EQ(std::count(rounds.begin(), rounds.end(), '\n'), 1 + 8);
}

TEST_F(Distributed, WorkerStartedBeforeTheServerConnects) {
  const int port = FreePort();
  const std::string addr = absl::StrCat("127.0.0.1:", port);
  StartWorker("learner", addr);
  StartWorker("evaluator", addr);
  std::this_thread::sleep_for(milliseconds(1500));
  StartServer(port);
  ExpectSameAsReference(Submit());
}

TEST_F(Distributed, DepthTwoEvaluatorsGiveTheReferenceResult) {
  StartServer(0);
  StartWorker("learner");
  // Two units leased ahead of the running one, up to 3 units per response.
  for (int i = 0; i < 2; ++i) {
    Spawn({Bin("worker/scoe-worker"), "--server", addr_, "--role", "evaluator",
           "--depth", "2", "--lease-units", "3"},
          absl::StrCat("evaluator-depth2-", i, ".log"));
  }
  const std::string job = Submit();
  // While the first snapshot runs, more units are leased than there are
  // evaluators to run them.
  WaitUntil(job, [](const v1::JobStatus& s) {
    return s.units_leased() > 2 || s.state() != v1::JOB_STATE_RUNNING;
  });
  ExpectSameAsReference(job);
  EXPECT_EQ(Status(job).leases_expired(), 0);
}

// Mixed fleets: a job is pinned to the numerics fingerprint of the worker that
// takes its first unit, and workers with another fingerprint (played here with
// the test hook --numerics-fingerprint-override) get none of its units,
// before the pin or after, and say why in their log, once. The result is the
// reference's.
TEST_F(Distributed, WorkersWithOtherNumericsGetNoUnitsOfAPinnedJob) {
  std::string out;
  ASSERT_EQ(Cli({"version"}, &out), 0) << out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      out, m, std::regex(R"(^scoe numerics (scoe-nn-[0-9]+/[0-9a-f]{8}) )")))
      << out;
  const std::string numerics = m[1];
  EXPECT_EQ(
      WaitFor(Spawn({Bin("worker/scoe-worker"), "--version"}, "version.log"),
              milliseconds(10000)),
      0);
  EXPECT_NE(Slurp(dir_ + "/version.log")
                .find(absl::StrCat("scoe-worker numerics ", numerics, " ")),
            std::string::npos)
      << Slurp(dir_ + "/version.log");

  const std::string other = "scoe-nn-0/00000000";
  auto odd_worker = [&](const std::string& role) {
    return Spawn({Bin("worker/scoe-worker"), "--server", addr_, "--role", role,
                  "--numerics-fingerprint-override", other},
                 absl::StrCat(role, "-other.log"));
  };
  StartServer(0);
  // There before the job: it competes for the job's first units, but the
  // connected learner has other numerics than it.
  const pid_t odd_evaluator = odd_worker("evaluator");
  const pid_t learner = StartWorker("learner");
  const std::string learner_log =
      absl::StrCat(dir_, "/learner-", workers_started_, ".log");
  StartWorker("evaluator");
  // The learner must be connected before the job exists, or the odd
  // evaluator, alone with its numerics, could pin it.
  const auto registered_by = steady_clock::now() + milliseconds(20000);
  while (Slurp(learner_log).find("registered with") == std::string::npos &&
         steady_clock::now() < registered_by) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  ASSERT_NE(Slurp(learner_log).find("registered with"), std::string::npos);
  const std::string job = Submit();
  WaitUntil(job, [](const v1::JobStatus& s) {
    return !s.numerics_fingerprint().empty() ||
           s.state() != v1::JOB_STATE_RUNNING;
  });
  EXPECT_EQ(Status(job).numerics_fingerprint(), numerics);
  // With the job's learner stopped, the job waits for a learner with its
  // numerics: a learner with other numerics is there but gets nothing.
  kill(learner, SIGSTOP);
  const pid_t odd_learner = odd_worker("learner");
  const std::string why =
      absl::StrCat("not served: job ", job, " is pinned to numerics ", numerics,
                   "; this worker has ", other);
  for (const std::string log : {"learner-other.log", "evaluator-other.log"}) {
    const auto end = steady_clock::now() + milliseconds(30000);
    while (Slurp(dir_ + "/" + log).find(why) == std::string::npos &&
           steady_clock::now() < end) {
      std::this_thread::sleep_for(milliseconds(20));
    }
    EXPECT_NE(Slurp(dir_ + "/" + log).find(why), std::string::npos)
        << log << ":\n"
        << Slurp(dir_ + "/" + log);
  }
  EXPECT_EQ(Status(job).state(), v1::JOB_STATE_RUNNING);
  kill(learner, SIGCONT);
  ExpectSameAsReference(job);

  EXPECT_EQ(Cli(Remote({"status", job}), &out), 0) << out;
  EXPECT_NE(out.find(absl::StrCat("numerics: ", numerics)), std::string::npos)
      << out;
  EXPECT_EQ(Cli(Remote({"list"}), &out), 0) << out;
  EXPECT_NE(out.find(numerics), std::string::npos) << out;
  // The odd workers ran nothing and said why once (the server repeats the
  // reason with every empty answer).
  kill(odd_learner, SIGTERM);
  kill(odd_evaluator, SIGTERM);
  EXPECT_EQ(WaitFor(odd_learner, milliseconds(10000)), 0);
  EXPECT_EQ(WaitFor(odd_evaluator, milliseconds(10000)), 0);
  for (const std::string log : {"learner-other.log", "evaluator-other.log"}) {
    const std::string text = Slurp(dir_ + "/" + log);
    EXPECT_NE(text.find("stopping after 0 units"), std::string::npos) << text;
    EXPECT_EQ(text.find(why), text.rfind(why)) << text;
  }
  EXPECT_NE(
      Slurp(dir_ + "/server.log")
          .find(absl::StrCat("job ", job, ": pinned to numerics ", numerics)),
      std::string::npos);
}

// The bytes of a reflection request with one string field set.
std::string ReflectionRequest(int field, const std::string& value) {
  std::string out;
  google::protobuf::io::StringOutputStream raw(&out);
  google::protobuf::io::CodedOutputStream coded(&raw);
  coded.WriteTag((field << 3) | 2);
  coded.WriteVarint32(value.size());
  coded.WriteString(value);
  coded.Trim();
  return out;
}

// The length-delimited fields `number` of a message, decoded without its
// schema.
std::vector<std::string> Fields(const std::string& message, int number) {
  google::protobuf::UnknownFieldSet fields;
  std::vector<std::string> out;
  if (!fields.ParseFromString(message)) return out;
  for (int i = 0; i < fields.field_count(); ++i) {
    const google::protobuf::UnknownField& f = fields.field(i);
    if (f.number() == number &&
        f.type() == google::protobuf::UnknownField::TYPE_LENGTH_DELIMITED)
      out.push_back(f.length_delimited());
  }
  return out;
}

// One request/response exchange on grpc.reflection.v1alpha's bidirectional
// stream, as generic tools (grpcurl, grpc_cli) do it.
std::string Reflect(grpc::Channel* channel, const std::string& request) {
  auto ctx = rpc::MakeContext("", absl::Seconds(10));
  const grpc::internal::RpcMethod method(
      "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
      grpc::internal::RpcMethod::BIDI_STREAMING);
  std::unique_ptr<grpc::ClientReaderWriter<grpc::ByteBuffer, grpc::ByteBuffer>>
      stream(grpc::internal::ClientReaderWriterFactory<
             grpc::ByteBuffer, grpc::ByteBuffer>::Create(channel, method,
                                                         ctx.get()));
  grpc::Slice slice(request);
  grpc::ByteBuffer out(&slice, 1);
  grpc::ByteBuffer in;
  std::string response;
  if (stream->Write(out) && stream->WritesDone() && stream->Read(&in)) {
    std::vector<grpc::Slice> slices;
    in.Dump(&slices).IgnoreError();
    for (const grpc::Slice& s : slices)
      response.append(reinterpret_cast<const char*>(s.begin()), s.size());
  }
  grpc::Status s = stream->Finish();
  EXPECT_TRUE(s.ok()) << s.error_message();
  return response;
}

TEST_F(Distributed, ReflectionListsAndDescribesTheServices) {
  StartServer(0);
  // list_services (field 7) -> list_services_response (6) -> service (1) ->
  // name (1).
  std::set<std::string> services;
  for (const std::string& list :
       Fields(Reflect(channel_.get(), ReflectionRequest(7, "")), 6)) {
    for (const std::string& service : Fields(list, 1)) {
      for (const std::string& name : Fields(service, 1)) services.insert(name);
    }
  }
  EXPECT_TRUE(services.count("scoe.v1.WorkerService")) << services.size();
  EXPECT_TRUE(services.count("scoe.v1.JobService")) << services.size();
  EXPECT_TRUE(services.count("grpc.reflection.v1alpha.ServerReflection"));
  // file_containing_symbol (4) -> file_descriptor_response (4) -> the
  // serialized FileDescriptorProtos (1), with their dependencies: enough to
  // build the service's descriptor, as a generic client would.
  google::protobuf::DescriptorPool pool;
  std::vector<google::protobuf::FileDescriptorProto> files;
  for (const std::string& r : Fields(
           Reflect(channel_.get(), ReflectionRequest(4, "scoe.v1.JobService")),
           4)) {
    for (const std::string& bytes : Fields(r, 1)) {
      files.emplace_back();
      ASSERT_TRUE(files.back().ParseFromString(bytes));
    }
  }
  ASSERT_FALSE(files.empty());
  // Dependencies first: build what can be built until nothing is left.
  const size_t rounds = files.size();
  for (size_t round = 0; round < rounds && !files.empty(); ++round) {
    for (auto it = files.begin(); it != files.end();) {
      bool deps_built = true;
      for (const std::string& d : it->dependency())
        deps_built &= pool.FindFileByName(d) != nullptr;
      if (deps_built) {
        ASSERT_NE(pool.BuildFile(*it), nullptr) << it->name();
        it = files.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (const auto& f : files) {
    ADD_FAILURE() << "not built: " << f.name() << " (depends on "
                  << absl::StrJoin(f.dependency(), ", ") << ")";
  }
  const google::protobuf::ServiceDescriptor* jobs =
      pool.FindServiceByName("scoe.v1.JobService");
  ASSERT_NE(jobs, nullptr);
  const google::protobuf::MethodDescriptor* submit =
      jobs->FindMethodByName("Submit");
  ASSERT_NE(submit, nullptr);
  EXPECT_EQ(submit->input_type()->full_name(), "scoe.v1.SubmitRequest");
  EXPECT_NE(submit->input_type()->FindFieldByName("spec"), nullptr);
  EXPECT_TRUE(jobs->FindMethodByName("Watch")->server_streaming());
}

// One sample line of the Prometheus text format: name, labels, value.
struct Sample {
  std::string name;
  std::map<std::string, std::string> labels;
  double value = 0;
};

// HTTP GET of `path` on 127.0.0.1:`port`; the body.
std::string HttpGet(int port, const std::string& path) {
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  timeval tv{10, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  std::string reply;
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0) {
    const std::string req =
        absl::StrCat("GET ", path, " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n");
    if (write(fd, req.data(), req.size()) == static_cast<ssize_t>(req.size())) {
      char buf[65536];
      ssize_t n;
      while ((n = read(fd, buf, sizeof(buf))) > 0) reply.append(buf, n);
    }
  }
  close(fd);
  const size_t body = reply.find("\r\n\r\n");
  EXPECT_NE(reply.find(" 200 "), std::string::npos) << reply.substr(0, 200);
  return body == std::string::npos ? "" : reply.substr(body + 4);
}

// Parses the text exposition format strictly: every line is a # HELP or
// # TYPE comment or a sample `name{k="v",...} value`; anything else fails
// the test. Records each family's TYPE in `types`.
std::vector<Sample> ParseExposition(const std::string& text,
                                    std::map<std::string, std::string>* types) {
  std::vector<Sample> out;
  const std::regex sample(
      R"(^([a-zA-Z_:][a-zA-Z0-9_:]*)(\{(.*)\})? ([-+0-9.eEInfaN]+)( [0-9]+)?$)");
  const std::regex label(R"re(([a-zA-Z_][a-zA-Z0-9_]*)="((?:[^"\\]|\\.)*)")re");
  const std::regex comment(
      R"(^# (HELP|TYPE) ([a-zA-Z_:][a-zA-Z0-9_:]*) (.*)$)");
  for (absl::string_view l : absl::StrSplit(text, '\n', absl::SkipEmpty())) {
    const std::string line(l);
    std::smatch m;
    if (std::regex_match(line, m, comment)) {
      if (m[1] == "TYPE") (*types)[m[2]] = m[3];
      continue;
    }
    if (!std::regex_match(line, m, sample)) {
      ADD_FAILURE() << "not Prometheus text: " << line;
      continue;
    }
    Sample s;
    s.name = m[1];
    const std::string labels = m[3];
    for (auto it = std::sregex_iterator(labels.begin(), labels.end(), label);
         it != std::sregex_iterator(); ++it) {
      s.labels[(*it)[1]] = (*it)[2];
    }
    // prometheus-cpp writes NaN as "Nan" (an empty summary's quantiles).
    if (m[4] == "Nan")
      s.value = std::nan("");
    else
      EXPECT_TRUE(absl::SimpleAtod(std::string(m[4]), &s.value)) << line;
    out.push_back(std::move(s));
  }
  return out;
}

TEST_F(Distributed, MetricsAreServedInThePrometheusFormat) {
  const int metrics_port = FreePort();
  StartServer(0,
              {"--metrics-listen", absl::StrCat("127.0.0.1:", metrics_port)});
  StartWorker("learner");
  StartWorker("evaluator");
  const std::string job = Submit();
  ExpectSameAsReference(job);
  const v1::JobStatus st = Status(job);
  std::map<std::string, std::string> types;
  const std::vector<Sample> samples =
      ParseExposition(HttpGet(metrics_port, "/metrics"), &types);
  auto value = [&](const std::string& name,
                   const std::map<std::string, std::string>& labels) {
    double sum = 0;
    int found = 0;
    for (const Sample& s : samples) {
      if (s.name != name) continue;
      bool match = true;
      for (const auto& [k, v] : labels) {
        auto it = s.labels.find(k);
        match &= it != s.labels.end() && it->second == v;
      }
      if (match) {
        sum += s.value;
        ++found;
      }
    }
    EXPECT_GT(found, 0) << name;
    return sum;
  };
  EXPECT_EQ(types["scoe_units_completed_total"], "counter");
  EXPECT_EQ(types["scoe_queue_depth"], "gauge");
  EXPECT_EQ(types["scoe_unit_run_seconds"], "histogram");
  EXPECT_EQ(types["scoe_lease_latency_seconds"], "histogram");
  // The counters agree with the job's status.
  EXPECT_EQ(value("scoe_units_completed_total", {{"job", job}}),
            st.units_completed());
  EXPECT_GT(value("scoe_units_completed_total",
                  {{"job", job}, {"role", "learner"}, {"mode", "scoe"}}),
            0);
  EXPECT_EQ(value("scoe_episodes_total", {{"job", job}}), st.episodes());
  EXPECT_EQ(value("scoe_evaluations_total", {{"job", job}}),
            st.time().evaluations());
  EXPECT_EQ(value("scoe_queue_depth", {{"job", job}, {"role", "evaluator"}}),
            0);
  EXPECT_EQ(value("scoe_jobs", {{"state", "succeeded"}}), 1);
  EXPECT_GE(value("scoe_model_fetches_total", {}), 1);
  // Every accepted result went through the result log, in group commits
  // (the counters are synced every 100 ms, so they may lag the last ones).
  EXPECT_EQ(types["scoe_result_log_records_total"], "counter");
  EXPECT_GT(value("scoe_result_log_appends_total", {}), 0);
  EXPECT_GE(value("scoe_result_log_records_total", {}),
            value("scoe_result_log_appends_total", {}));
  // One run-time observation per accepted unit.
  EXPECT_EQ(value("scoe_unit_run_seconds_count", {}), st.units_completed());
  // One latency observation per LeaseUnit answer with units (several units
  // per answer are possible).
  EXPECT_GT(value("scoe_lease_latency_seconds_count", {}), 0);
  EXPECT_LE(value("scoe_lease_latency_seconds_count", {}),
            value("scoe_leases_issued_total", {}));
  EXPECT_GE(value("scoe_leases_issued_total", {{"job", job}}),
            st.units_completed());
  EXPECT_EQ(value("scoe_unit_run_seconds_bucket",
                  {{"role", "evaluator"}, {"le", "+Inf"}}),
            value("scoe_units_completed_total", {{"role", "evaluator"}}));
}

TEST_F(Distributed, SigtermStopsServerAndWorkerCleanly) {
  pid_t server = StartServer(0);
  pid_t worker = StartWorker("evaluator");
  std::this_thread::sleep_for(milliseconds(500));
  kill(worker, SIGTERM);
  EXPECT_EQ(WaitFor(worker, milliseconds(10000)), 0);
  kill(server, SIGTERM);
  EXPECT_EQ(WaitFor(server, milliseconds(10000)), 0);
}

TEST_F(Distributed, TokenIsRequired) {
  const std::string token_file = SecretFile("token", "s3cret\n");
  StartServer(0, {"--token-file", token_file});
  v1::ListResponse list;
  {
    auto ctx = rpc::MakeContext("", absl::Seconds(5));
    EXPECT_EQ(jobs_->List(ctx.get(), v1::ListRequest(), &list).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
  }
  {
    auto ctx = rpc::MakeContext("wrong", absl::Seconds(5));
    v1::RegisterRequest req;
    req.set_role(v1::ROLE_EVALUATOR);
    v1::RegisterResponse resp;
    EXPECT_EQ(workers_->Register(ctx.get(), req, &resp).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
  }
  {
    auto ctx = rpc::MakeContext("s3cret", absl::Seconds(5));
    EXPECT_TRUE(jobs_->List(ctx.get(), v1::ListRequest(), &list).ok());
  }
  std::string out;
  EXPECT_NE(Cli({"list", "--server", addr_}, &out), 0);
  EXPECT_NE(out.find("UNAUTHENTICATED"), std::string::npos) << out;
  EXPECT_EQ(Cli({"list", "--server", addr_, "--token-file", token_file}, &out),
            0)
      << out;
  // No token on a command line: the flag is gone.
  EXPECT_EQ(Cli({"list", "--server", addr_, "--token", "s3cret"}, &out), 2);
  EXPECT_NE(out.find("--token"), std::string::npos) << out;
}

// Token files readable by others are refused by every binary, naming the
// mode and what is needed; the tokens file gives roles; the CLI also takes
// its token from $SCOE_TOKEN.
TEST_F(Distributed, TokenFilesAndRoles) {
  std::string out;
  // A server given `flag file` exits 2 before it listens; its log.
  auto refused_server = [&](const std::string& flag, const std::string& file) {
    const std::string log = "refused-" + flag.substr(2) + ".log";
    const pid_t server =
        Spawn({Bin("server/scoe-server"), "--listen", "127.0.0.1:0",
               "--data-dir", dir_ + "/data", flag, file},
              log);
    EXPECT_EQ(WaitFor(server, milliseconds(20000)), 2);
    return Slurp(dir_ + "/" + log);
  };
  const std::string open_file = SecretFile("open-token", "s3cret\n", 0644);
  out = refused_server("--token-file", open_file);
  EXPECT_NE(out.find("mode 0644"), std::string::npos) << out;
  EXPECT_NE(out.find("0600 or 0400"), std::string::npos) << out;
  const std::string bad =
      SecretFile("bad-tokens", "admin a-token\nroot r-token\n");
  out = refused_server("--tokens-file", bad);
  EXPECT_NE(out.find(bad + ":2: unknown role 'root'"), std::string::npos)
      << out;
  EXPECT_NE(out.find("admin, worker, viewer"), std::string::npos) << out;
  const std::string tokens = SecretFile(
      "tokens", "# roles\nadmin adm-1\nworker wrk-1\nviewer vwr-1\n", 0400);
  StartServer(0, {"--tokens-file", tokens});
  const std::string viewer = SecretFile("viewer", "vwr-1\n");
  const std::string worker = SecretFile("worker", "wrk-1\n");
  const std::string admin = SecretFile("admin", "adm-1\n");
  EXPECT_EQ(Cli(Remote({"list", "--token-file", viewer}), &out), 0) << out;
  EXPECT_EQ(Cli(Remote({"list", "--token-file", worker}), &out), 2) << out;
  EXPECT_NE(out.find("PERMISSION_DENIED"), std::string::npos) << out;
  EXPECT_EQ(Cli(Remote({"cancel", "j1", "--token-file", viewer}), &out), 2)
      << out;
  EXPECT_NE(out.find("PERMISSION_DENIED"), std::string::npos) << out;
  EXPECT_NE(out.find("role viewer"), std::string::npos) << out;
  EXPECT_EQ(Cli(Remote({"list", "--token-file", open_file}), &out), 2) << out;
  EXPECT_NE(out.find("mode 0644"), std::string::npos) << out;
  // $SCOE_TOKEN, for a shell session; and a worker with the worker token
  // registers (with a viewer token it is refused and exits).
  setenv("SCOE_TOKEN", "adm-1", 1);
  const int rc = Cli(Remote({"list"}), &out);
  unsetenv("SCOE_TOKEN");
  EXPECT_EQ(rc, 0) << out;
  const pid_t refused = Spawn({Bin("worker/scoe-worker"), "--server", addr_,
                               "--role", "evaluator", "--token-file", viewer},
                              "viewer-worker.log");
  EXPECT_NE(WaitFor(refused, milliseconds(20000)), 0);
  out = Slurp(dir_ + "/viewer-worker.log");
  EXPECT_NE(out.find("PERMISSION_DENIED"), std::string::npos) << out;
}

// grpc.health.v1 answers without the token (probes carry none), knows the
// scoe services, and turns NOT_SERVING when the server is told to stop.
TEST_F(Distributed, HealthServiceAnswersWithoutTokenAndStopsServing) {
  pid_t server =
      StartServer(0, {"--token-file", SecretFile("token", "s3cret\n")});
  std::string out;
  EXPECT_EQ(Cli({"health", "--server", addr_}, &out), 0) << out;
  EXPECT_NE(out.find("SERVING"), std::string::npos) << out;
  EXPECT_EQ(
      Cli({"health", "--server", addr_, "--service", "scoe.v1.WorkerService"},
          &out),
      0)
      << out;
  EXPECT_EQ(
      Cli({"health", "--server", addr_, "--service", "scoe.v1.Nope"}, &out), 2)
      << out;
  EXPECT_NE(out.find("NOT_FOUND"), std::string::npos) << out;

  auto health = grpc::health::v1::Health::NewStub(channel_);
  grpc::health::v1::HealthCheckRequest req;
  req.set_service("scoe.v1.JobService");
  auto ctx = rpc::MakeContext("", absl::Seconds(20));
  auto watch = health->Watch(ctx.get(), req);
  grpc::health::v1::HealthCheckResponse resp;
  ASSERT_TRUE(watch->Read(&resp));
  EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  kill(server, SIGTERM);
  ASSERT_TRUE(watch->Read(&resp)) << "the stream ended without NOT_SERVING";
  EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::NOT_SERVING);
  ctx->TryCancel();
  EXPECT_EQ(WaitFor(server, milliseconds(10000)), 0);
  // Unreachable: exit 2, and the message names the server.
  EXPECT_EQ(Cli({"health", "--server", addr_, "--timeout", "1"}, &out), 2);
  EXPECT_NE(out.find(addr_), std::string::npos) << out;
}

TEST_F(Distributed, MalformedRequestsGetTheRightCodes) {
  StartServer(0);
  auto call = [&](auto method, const auto& req, auto* resp) {
    auto ctx = rpc::MakeContext("", absl::Seconds(10));
    return ((*workers_).*method)(ctx.get(), req, resp).error_code();
  };
  // An invalid spec.
  {
    v1::SubmitRequest req;
    req.mutable_spec()->set_episodes(-5);
    v1::SubmitResponse resp;
    auto ctx = rpc::MakeContext("", absl::Seconds(10));
    grpc::Status s = jobs_->Submit(ctx.get(), req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << s.error_message();
    EXPECT_NE(s.error_message().find("episodes"), std::string::npos)
        << s.error_message();
  }
  // Unknown job.
  {
    v1::GetModelRequest req;
    req.set_job_id("j999");
    v1::GetModelResponse resp;
    EXPECT_EQ(call(&v1::WorkerService::Stub::GetModel, req, &resp),
              grpc::StatusCode::NOT_FOUND);
    v1::GetJobRequest g;
    g.set_job_id("nope");
    v1::JobStatus st;
    auto ctx = rpc::MakeContext("", absl::Seconds(5));
    EXPECT_EQ(jobs_->Get(ctx.get(), g, &st).error_code(),
              grpc::StatusCode::NOT_FOUND);
  }
  // Unknown worker.
  {
    v1::LeaseUnitRequest req;
    req.set_worker_id("w404");
    v1::LeaseUnitResponse resp;
    EXPECT_EQ(call(&v1::WorkerService::Stub::LeaseUnit, req, &resp),
              grpc::StatusCode::NOT_FOUND);
  }
  // A real job and a hand-driven evaluator.
  const std::string job = Submit();
  v1::RegisterRequest reg;
  reg.set_role(v1::ROLE_EVALUATOR);
  v1::RegisterResponse me;
  ASSERT_EQ(call(&v1::WorkerService::Stub::Register, reg, &me),
            grpc::StatusCode::OK);
  v1::LeaseUnitRequest lreq;
  lreq.set_worker_id(me.worker_id());
  lreq.set_wait_ms(5000);
  v1::LeaseUnitResponse lease;
  ASSERT_EQ(call(&v1::WorkerService::Stub::LeaseUnit, lreq, &lease),
            grpc::StatusCode::OK);
  ASSERT_TRUE(lease.has_unit());
  ASSERT_TRUE(lease.unit().has_eval());
  // Stale (future) model version.
  {
    v1::GetModelRequest req;
    req.set_job_id(job);
    req.set_version(lease.unit().eval().model_version() + 7);
    v1::GetModelResponse resp;
    EXPECT_EQ(call(&v1::WorkerService::Stub::GetModel, req, &resp),
              grpc::StatusCode::FAILED_PRECONDITION);
    req.set_version(lease.unit().eval().model_version());
    EXPECT_EQ(call(&v1::WorkerService::Stub::GetModel, req, &resp),
              grpc::StatusCode::OK);
  }
  v1::CompleteUnitRequest creq;
  creq.set_worker_id(me.worker_id());
  creq.set_lease_id(lease.lease_id());
  creq.mutable_result()->set_job_id(job);
  creq.mutable_result()->set_unit_id(lease.unit().unit_id());
  v1::CompleteUnitResponse cresp;
  // Too few outcomes for the unit.
  creq.mutable_result()->mutable_eval()->add_outcomes()->set_steps(1);
  EXPECT_EQ(call(&v1::WorkerService::Stub::CompleteUnit, creq, &cresp),
            grpc::StatusCode::INVALID_ARGUMENT);
  // A training result for an evaluation unit.
  creq.mutable_result()->mutable_train();
  EXPECT_EQ(call(&v1::WorkerService::Stub::CompleteUnit, creq, &cresp),
            grpc::StatusCode::INVALID_ARGUMENT);
  // A unit never issued.
  creq.mutable_result()->set_unit_id(987654);
  EXPECT_EQ(call(&v1::WorkerService::Stub::CompleteUnit, creq, &cresp),
            grpc::StatusCode::NOT_FOUND);
  // Absurd wait.
  lreq.set_wait_ms(-1);
  EXPECT_EQ(call(&v1::WorkerService::Stub::LeaseUnit, lreq, &lease),
            grpc::StatusCode::INVALID_ARGUMENT);
  // An oversized message is refused by the transport.
  {
    v1::RegisterRequest big;
    big.set_role(v1::ROLE_EVALUATOR);
    big.set_name(std::string(rpc::kMaxMessageBytes + 16, 'x'));
    v1::RegisterResponse resp;
    EXPECT_EQ(call(&v1::WorkerService::Stub::Register, big, &resp),
              grpc::StatusCode::RESOURCE_EXHAUSTED);
    big.set_name(std::string(1000, 'x'));
    EXPECT_EQ(call(&v1::WorkerService::Stub::Register, big, &resp),
              grpc::StatusCode::INVALID_ARGUMENT);
  }
  // The job is unchanged by all this: real workers finish it with the reference
  // result.
  StartWorker("learner");
  StartWorker("evaluator");
  ExpectSameAsReference(job);
}

TEST_F(Distributed, TlsJobGivesTheReferenceAndPlaintextIsRefused) {
  MakeCerts();
  if (HasFatalFailure()) return;
  tls_ca_ = dir_ + "/ca.pem";
  StartServer(0, {"--tls-cert", dir_ + "/server.pem", "--tls-key",
                  dir_ + "/server.key"});
  EXPECT_NE(Slurp(dir_ + "/server.log").find("(TLS"), std::string::npos);
  // Plaintext clients are refused: the CLI and a stub.
  std::string out;
  EXPECT_NE(Cli({"list", "--server", addr_}, &out), 0) << out;
  EXPECT_NE(out.find("UNAVAILABLE"), std::string::npos) << out;
  EXPECT_EQ(ListCode(StubWith(grpc::InsecureChannelCredentials()).get()),
            grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(Cli(Remote({"list"}), &out), 0) << out;
  // A job end to end over TLS: workers, submit, watch, results.
  StartWorker("learner");
  StartWorker("evaluator");
  ExpectSameAsReference(Submit());
}

TEST_F(Distributed, TlsClientCaRequiresAClientCertificate) {
  MakeCerts();
  if (HasFatalFailure()) return;
  tls_ca_ = dir_ + "/ca.pem";
  StartServer(0, {"--tls-cert", dir_ + "/server.pem", "--tls-key",
                  dir_ + "/server.key", "--tls-client-ca", tls_ca_});
  // The CLI presents no client certificate: refused.
  std::string out;
  EXPECT_NE(Cli(Remote({"list"}), &out), 0) << out;
  EXPECT_NE(out.find("UNAVAILABLE"), std::string::npos) << out;
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = Slurp(tls_ca_);
  EXPECT_EQ(ListCode(StubWith(grpc::SslCredentials(ssl)).get()),
            grpc::StatusCode::UNAVAILABLE);
  // With a client certificate signed by the client CA: accepted.
  ssl.pem_cert_chain = Slurp(dir_ + "/client.pem");
  ssl.pem_private_key = Slurp(dir_ + "/client.key");
  EXPECT_EQ(ListCode(StubWith(grpc::SslCredentials(ssl)).get()),
            grpc::StatusCode::OK);
  // The CLI presenting that certificate is accepted too.
  std::vector<std::string> args = Remote({"list"});
  args.insert(args.end(), {"--tls-cert", dir_ + "/client.pem", "--tls-key",
                           dir_ + "/client.key"});
  EXPECT_EQ(Cli(args, &out), 0) << out;
  // Half a client identity is malformed input.
  args.resize(args.size() - 2);
  EXPECT_EQ(Cli(args, &out), 2) << out;
  EXPECT_NE(out.find("--tls-key"), std::string::npos) << out;
}

}  // namespace
}  // namespace scoe
