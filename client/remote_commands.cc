// `scoe submit|list|status|watch|cancel|results|health`: the remote side of
// the CLI. Every call gets a fresh context with a deadline; `watch` follows the
// server's progress stream and reconnects if the server restarts.
#include "client/remote_commands.h"

#include <unistd.h>

#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "client/cli_common.h"
#include "client/job_options.h"
#include "client/remote.h"
#include "common/base/text_proto.h"
#include "flags/cli_flags.h"
#include "proto/health.grpc.pb.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/job_state.h"
#include "rpc/transport.h"

namespace scoe::cli {
namespace {

std::string LastTest(const v1::JobStatus& st) {
  // A certify job has no test set: its one curve point holds the whole
  // space's figures once the certification is done.
  if (st.mode() == "certify") {
    if (!st.last_test().has_whole_space_success_rate()) return "-";
    return absl::StrFormat("whole space: success %.2f%% failed %d gap %.1f",
                           100 * st.last_test().whole_space_success_rate(),
                           st.last_test().whole_space_failed(),
                           st.last_test().whole_space_mean_gap());
  }
  if (!st.has_last_test()) return "-";
  return absl::StrFormat(
      "score %.1f success %.1f%% gap %.1f", st.last_test().mean_score(),
      100 * st.last_test().success_rate(), st.last_test().mean_gap());
}

// JobStatus.numerics_fingerprint, or "-" while the job is not pinned.
const char* Numerics(const v1::JobStatus& st) {
  return st.numerics_fingerprint().empty() ? "-"
                                           : st.numerics_fingerprint().c_str();
}

// "stalled: cannot persist ..." for a job whose writes keep failing
// (JobStatus.persist_stall), else "".
std::string Stall(const v1::JobStatus& st) {
  if (!st.has_persist_stall() || st.persist_stall().file().empty()) return "";
  const v1::PersistStall& p = st.persist_stall();
  // The error names the file too: said once.
  absl::string_view error = p.error();
  absl::ConsumePrefix(&error, absl::StrCat("cannot write '", p.file(), "': "));
  return absl::StrCat("stalled: cannot persist '", p.file(), "': ", error,
                      " since ",
                      absl::FormatTime("%Y-%m-%dT%H:%M:%SZ",
                                       absl::FromUnixSeconds(p.since_unix()),
                                       absl::UTCTimeZone()),
                      " (", p.attempts(),
                      " attempts; no units leased until it can be written)");
}

void PrintStatus(const v1::JobStatus& st) {
  const std::string numerics =
      st.numerics_fingerprint().empty()
          ? "not pinned yet (no worker with a fingerprint has taken a unit)"
          : absl::StrCat(st.numerics_fingerprint(),
                         " (only workers with this fingerprint get its units)");
  std::printf(
      "job %s (%s, seed %llu%s%s): %s%s%s\n"
      "  phase %s, episodes %lld/%lld, generation %d, model version %lld\n"
      "  last test: %s\n"
      "  units: %d queued, %d leased, %lld completed, %lld duplicates ignored, "
      "%lld leases "
      "expired\n  evaluations %lld, cache hits %lld; wall %.1fs; restarts %d\n"
      "  numerics: %s\n",
      st.job_id().c_str(), st.mode().c_str(),
      static_cast<unsigned long long>(st.seed()), st.name().empty() ? "" : ", ",
      st.name().c_str(), rpc::JobStateName(st.state()),
      st.error().empty() ? "" : ": ", st.error().c_str(), st.phase().c_str(),
      static_cast<long long>(st.episodes()),
      static_cast<long long>(st.total_episodes()), st.generation(),
      static_cast<long long>(st.model_version()), LastTest(st).c_str(),
      st.units_queued(), st.units_leased(),
      static_cast<long long>(st.units_completed()),
      static_cast<long long>(st.duplicate_completions()),
      static_cast<long long>(st.leases_expired()),
      static_cast<long long>(st.time().evaluations()),
      static_cast<long long>(st.time().cache_hits()), st.wall_seconds(),
      st.restarts(), numerics.c_str());
  if (const std::string stall = Stall(st); !stall.empty())
    std::printf("  %s\n", stall.c_str());
}

struct SubmitArgs {
  Remote remote;
  JobOptions job;
};

int RunSubmit(const SubmitArgs& a) {
  auto spec = a.job.Build();
  if (!spec.ok()) return Fail(spec.status());
  auto conn = Connection::Open(a.remote);
  if (!conn.ok()) return Fail(conn.status());
  v1::SubmitRequest req;
  *req.mutable_spec() = *spec;
  v1::SubmitResponse resp;
  // Submission solves the test set on the server: allow a minute.
  if (auto s = conn->Call(&v1::JobService::Stub::Submit, req, &resp,
                          absl::Seconds(60));
      !s.ok()) {
    return Fail(s);
  }
  std::fprintf(stderr, "submitted %s job (seed %llu, %lld episodes)\n",
               resp.spec().mode().c_str(),
               static_cast<unsigned long long>(resp.spec().seed()),
               static_cast<long long>(resp.spec().episodes()));
  std::printf("%s\n", resp.job_id().c_str());
  return 0;
}

struct JobArgs {
  Remote remote;
  std::string job_id;
  std::string out;
  std::optional<double> reconnect_seconds;  // default 120
};

int RunList(const JobArgs& a) {
  auto conn = Connection::Open(a.remote);
  if (!conn.ok()) return Fail(conn.status());
  v1::ListResponse resp;
  if (auto s = conn->Call(&v1::JobService::Stub::List, v1::ListRequest(), &resp,
                          absl::Seconds(10));
      !s.ok()) {
    return Fail(s);
  }
  std::printf("%-6s %-10s %-7s %-6s %-11s %-17s %-9s %-18s %s\n", "job",
              "state", "mode", "seed", "phase", "episodes", "wall s",
              "numerics", "name");
  for (const v1::JobStatus& j : resp.jobs()) {
    std::printf("%-6s %-10s %-7s %-6llu %-11s %7lld/%-9lld %-9.1f %-18s %s\n",
                j.job_id().c_str(), rpc::JobStateName(j.state()),
                j.mode().c_str(), static_cast<unsigned long long>(j.seed()),
                j.phase().c_str(), static_cast<long long>(j.episodes()),
                static_cast<long long>(j.total_episodes()), j.wall_seconds(),
                Numerics(j), j.name().c_str());
    if (const std::string stall = Stall(j); !stall.empty())
      std::printf("       %s\n", stall.c_str());
  }
  return 0;
}

int RunStatus(const JobArgs& a) {
  auto conn = Connection::Open(a.remote);
  if (!conn.ok()) return Fail(conn.status());
  v1::GetJobRequest req;
  req.set_job_id(a.job_id);
  v1::JobStatus st;
  if (auto s =
          conn->Call(&v1::JobService::Stub::Get, req, &st, absl::Seconds(10));
      !s.ok()) {
    return Fail(s);
  }
  PrintStatus(st);
  return 0;
}

int RunCancel(const JobArgs& a) {
  auto conn = Connection::Open(a.remote);
  if (!conn.ok()) return Fail(conn.status());
  v1::CancelRequest req;
  req.set_job_id(a.job_id);
  v1::JobStatus st;
  if (auto s = conn->Call(&v1::JobService::Stub::Cancel, req, &st,
                          absl::Seconds(10));
      !s.ok()) {
    return Fail(s);
  }
  PrintStatus(st);
  return 0;
}

int RunWatch(const JobArgs& a) {
  return WatchJob(a.remote, a.job_id, a.reconnect_seconds, stdout);
}

int RunResults(const JobArgs& a) {
  auto conn = Connection::Open(a.remote);
  if (!conn.ok()) return Fail(conn.status());
  v1::FetchResultsRequest req;
  req.set_job_id(a.job_id);
  v1::FetchResultsResponse resp;
  if (auto s = conn->Call(&v1::JobService::Stub::FetchResults, req, &resp,
                          absl::Seconds(60));
      !s.ok()) {
    return Fail(s);
  }
  if (auto w = WriteFetchedResults(resp, a.out); !w.ok()) return Fail(w);
  std::printf("%d files of job %s in %s\n", resp.files_size(), a.job_id.c_str(),
              a.out.c_str());
  return 0;
}

struct HealthArgs {
  Remote remote;
  std::string service;
  std::optional<double> timeout_seconds;  // default 5
};

// grpc.health.v1.Health/Check: exit 0 when SERVING, kExitNo when the server
// answers anything else, kExitUsage when it cannot be reached or does not
// know the service.
int RunHealth(const HealthArgs& a) {
  auto ch = rpc::MakeChannel(a.remote.client);
  if (!ch.ok()) return Fail(ch.status());
  auto stub = grpc::health::v1::Health::NewStub(*ch);
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(a.service);
  grpc::health::v1::HealthCheckResponse resp;
  // Health needs no token; an empty one adds no metadata.
  auto ctx = rpc::MakeContext("", absl::Seconds(a.timeout_seconds.value_or(5)));
  grpc::Status s = stub->Check(ctx.get(), req, &resp);
  if (!s.ok()) return RpcFail(a.remote, s);
  const std::string name =
      grpc::health::v1::HealthCheckResponse::ServingStatus_Name(resp.status());
  std::printf("%s%s%s: %s\n", a.remote.client.server.c_str(),
              a.service.empty() ? "" : " ", a.service.c_str(), name.c_str());
  return resp.status() == grpc::health::v1::HealthCheckResponse::SERVING
             ? 0
             : kExitNo;
}

}  // namespace

int WatchJob(const Remote& remote, const std::string& job_id,
             std::optional<double> reconnect_seconds, std::FILE* end_out) {
  auto conn = Connection::Open(remote);
  if (!conn.ok()) return Fail(conn.status());
  const bool tty = isatty(fileno(stderr));
  absl::Time last_print = absl::InfinitePast();
  absl::Time lost_since = absl::InfinitePast();
  absl::Duration backoff = absl::Milliseconds(200);
  while (true) {
    v1::WatchRequest req;
    req.set_job_id(job_id);
    // A stream lives as long as the job; the deadline only bounds a silent
    // server (events come at least every 2 s), and the loop reconnects.
    auto ctx = conn->Context(absl::Hours(24 * 7));
    auto reader = conn->stub().Watch(ctx.get(), req);
    v1::JobStatus st;
    while (reader->Read(&st)) {
      lost_since = absl::InfinitePast();
      backoff = absl::Milliseconds(200);
      const absl::Time now = absl::Now();
      const bool end = rpc::JobEnded(st.state());
      if (end || now - last_print >=
                     (tty ? absl::Milliseconds(200) : absl::Seconds(5))) {
        last_print = now;
        const double frac = st.total_episodes() > 0
                                ? 1.0 * st.episodes() / st.total_episodes()
                                : 0;
        std::string eta = "?";
        if (frac > 0.02 && !end) {
          eta = absl::StrFormat("%.0fs", st.wall_seconds() * (1 - frac) / frac);
        }
        std::fprintf(stderr,
                     "%s%s %s episodes %lld/%lld  phase %s  generation %d  "
                     "last test: %s  "
                     "units q%d/l%d  elapsed %.0fs  eta %s%s",
                     tty ? "\r\033[K" : "", st.job_id().c_str(),
                     st.mode().c_str(), static_cast<long long>(st.episodes()),
                     static_cast<long long>(st.total_episodes()),
                     st.phase().c_str(), st.generation(), LastTest(st).c_str(),
                     st.units_queued(), st.units_leased(), st.wall_seconds(),
                     eta.c_str(), tty && !end ? "" : "\n");
      }
      if (end) {
        reader->Finish().IgnoreError();
        std::fprintf(end_out, "job %s %s%s%s (wall %.1fs)\n",
                     st.job_id().c_str(), rpc::JobStateName(st.state()),
                     st.error().empty() ? "" : ": ", st.error().c_str(),
                     st.wall_seconds());
        return st.state() == v1::JOB_STATE_SUCCEEDED ? 0 : kExitNo;
      }
    }
    grpc::Status s = reader->Finish();
    if (s.error_code() != grpc::StatusCode::UNAVAILABLE &&
        s.error_code() != grpc::StatusCode::DEADLINE_EXCEEDED && !s.ok()) {
      return RpcFail(remote, s);
    }
    const absl::Time now = absl::Now();
    if (lost_since == absl::InfinitePast()) {
      lost_since = now;
      std::fprintf(stderr, "%sscoe: lost %s (%s); reconnecting\n",
                   tty ? "\n" : "", remote.client.server.c_str(),
                   s.error_message().c_str());
    } else if (now - lost_since >
               absl::Seconds(reconnect_seconds.value_or(120))) {
      return RpcFail(remote, s);
    }
    absl::SleepFor(backoff);
    backoff = std::min(backoff * 2, absl::Seconds(5));
  }
}

void AddRemoteCommands(CLI::App& app) {
  {
    auto a = std::make_shared<SubmitArgs>();
    auto* cmd = app.add_subcommand(
        "submit", "Submit a job to scoe-server (prints its id)");
    a->remote.Add(cmd);
    a->job.Add(cmd);
    SetRunner(cmd, [a]() { return RunSubmit(*a); });
  }
  {
    auto a = std::make_shared<JobArgs>();
    auto* cmd = app.add_subcommand("list", "List the server's jobs");
    a->remote.Add(cmd);
    SetRunner(cmd, [a]() { return RunList(*a); });
  }
  {
    auto a = std::make_shared<HealthArgs>();
    auto* cmd = app.add_subcommand(
        "health",
        "Ask scoe-server's grpc.health.v1 service whether it is serving (exit "
        "0 serving, 1 not serving, 2 unreachable)");
    a->remote.Add(cmd);
    cmd->add_option("--service", a->service,
                    "Service to ask about, e.g. scoe.v1.JobService (default: "
                    "the whole server)");
    flags::AddNumber(cmd, "--timeout", &a->timeout_seconds, 0.001, 3600.0,
                     "Seconds to wait for the answer, 0.001..3600 (default 5)");
    SetRunner(cmd, [a]() { return RunHealth(*a); });
  }
  struct Spec {
    const char* name;
    const char* help;
    int (*run)(const JobArgs&);
  };
  const Spec specs[] = {
      {"status", "Show a job's status", RunStatus},
      {"watch",
       "Follow a job's progress; exit 0 if it succeeds, 1 if it fails or is "
       "cancelled",
       RunWatch},
      {"cancel", "Cancel a running job", RunCancel},
      {"results", "Fetch a finished job's results directory", RunResults},
  };
  for (const Spec& sp : specs) {
    auto a = std::make_shared<JobArgs>();
    auto* cmd = app.add_subcommand(sp.name, sp.help);
    a->remote.Add(cmd);
    cmd->add_option("job", a->job_id, "Job id (from scoe submit / scoe list)")
        ->required();
    if (std::string(sp.name) == "results") {
      cmd->add_option("--out", a->out, "Results directory")->required();
    }
    if (std::string(sp.name) == "watch") {
      flags::AddNumber(cmd, "--reconnect-seconds", &a->reconnect_seconds, 0.0,
                       86400.0,
                       "Give up after the server has been unreachable this "
                       "long, 0..86400 seconds (default 120)");
    }
    auto run = sp.run;
    SetRunner(cmd, [a, run]() { return run(*a); });
  }
}

}  // namespace scoe::cli
