// `scoe certify`: a model's greedy agent on every valid scenario of its
// layout against the exact optimum (common/eval/certify.h), with the
// optima cached per layout (common/eval/optima_cache.h), and optionally
// where a job's hardest.csv falls in the whole space and how much of the
// worst 1% a job's buffer (--members) holds.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "client/cli_common.h"
#include "client/remote.h"
#include "client/remote_commands.h"
#include "common/base/text_proto.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index.h"
#include "common/eval/certify.h"
#include "common/eval/certify_units.h"
#include "common/eval/optima_cache.h"
#include "common/evolution/job_spec.h"
#include "common/learner/dqn.h"
#include "common/results/results_files.h"
#include "flags/cli_flags.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/message_differencer.h"
#include "proto/scoe_service.grpc.pb.h"

namespace scoe::cli {
namespace {

struct CertifyArgs {
  ModelOptions agent;
  LayoutOptions layout;
  bool json = false;
  std::optional<int> worst;    // default 10
  std::optional<int> threads;  // default: all cores
  std::optional<int> batch;    // default 500
  std::string hardest;
  std::string members;
  std::optional<std::string> cache_dir;  // default DefaultCacheDir()
  bool no_cache = false;
  // --server: certify as a job of the service (RunRemoteCertify).
  Remote remote;
  bool detach = false;
  std::optional<double> reconnect_seconds;
};

double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t)
      .count();
}

// The model's layout, or an error when --layout names another one.
absl::StatusOr<FactoryLayout> ModelLayout(const CertifyArgs& a,
                                          const Model& model) {
  auto own = LayoutFromProto(model.layout());
  if (!own.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "model '", a.agent.path(), "': its layout: ", own.status().message()));
  }
  if (a.layout.layout_path.empty()) return own;
  auto given = a.layout.Load();
  if (!given.ok()) return given.status();
  google::protobuf::util::MessageDifferencer diff;
  std::string report;
  diff.ReportDifferencesToString(&report);
  if (!diff.Compare(own->source, given->source)) {
    // The first differences name the problem; a whole other layout would
    // fill the screen.
    constexpr int kShown = 6;
    std::vector<absl::string_view> lines =
        absl::StrSplit(absl::StripTrailingAsciiWhitespace(report), '\n');
    if (static_cast<int>(lines.size()) > kShown) {
      lines.resize(kShown);
      lines.push_back("...");
    }
    report = absl::StrJoin(lines, "\n");
    return absl::InvalidArgumentError(absl::StrCat(
        "--layout ", a.layout.layout_path, " is not the layout model '",
        a.agent.path(),
        "' was trained on (certify plays the agent on its own domain; leave "
        "out --layout to use the model's); model -> file:\n",
        report));
  }
  return own;
}

// A one-line progress display on a terminal; nothing otherwise.
CertifyProgress ProgressDisplay() {
  if (!isatty(fileno(stderr))) return nullptr;
  return [](absl::string_view stage, int64_t done, int64_t total) {
    std::fprintf(stderr, "\r\033[K%s %lld/%lld (%.0f%%)",
                 std::string(stage).c_str(), static_cast<long long>(done),
                 static_cast<long long>(total),
                 total > 0 ? 100.0 * done / total : 100.0);
    if (done == total) std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
  };
}

void Note(const std::string& text) {
  std::fprintf(stderr, "scoe: %s\n", text.c_str());
}

// The optima of `masks`: from the cache when it checks out, else computed
// (and saved). `source` says which.
absl::StatusOr<std::vector<int>> Optima(const CertifyArgs& a,
                                        const FactoryLayout& layout,
                                        const std::vector<uint64_t>& masks,
                                        int threads, std::string* source) {
  const std::string dir = a.cache_dir.value_or(DefaultCacheDir());
  const bool cached = !a.no_cache && !dir.empty();
  const std::string path = cached ? OptimaCachePath(dir, layout) : "";
  if (cached) {
    auto hit = LoadOptimaCache(path, layout, masks);
    if (hit.ok()) {
      *source = absl::StrCat("the cache ", path);
      return hit;
    }
    if (absl::IsNotFound(hit.status())) {
      Note(absl::StrCat("no optima cached for this layout yet; computing the ",
                        masks.size(), " optima (saved to ", path, ")"));
    } else {
      Note(
          absl::StrCat(hit.status().message(), "; computing the optima again"));
    }
  }
  auto optima = SolveAll(layout, masks, threads, ProgressDisplay());
  if (!optima.ok()) return optima.status();
  *source = "the planner";
  if (cached) {
    if (auto s = SaveOptimaCache(path, layout, masks, *optima); !s.ok()) {
      Note(absl::StrCat("cannot save the optima cache: ", s.message(),
                        " (continuing without it)"));
      *source = "the planner, not cached";
    } else {
      *source = absl::StrCat("the planner, saved to ", path);
    }
  }
  return optima;
}

// The report as local certify prints it: a table, or JSON.
int PrintReport(const CertifyReport& report, bool json) {
  if (json) {
    google::protobuf::util::JsonPrintOptions options;
    options.add_whitespace = true;
    options.always_print_primitive_fields = true;
    options.preserve_proto_field_names = true;
    std::string text;
    if (auto s =
            google::protobuf::util::MessageToJsonString(report, &text, options);
        !s.ok()) {
      return Fail(absl::InternalError(
          absl::StrCat("cannot print the report as JSON: ", s.ToString())));
    }
    std::fputs(text.c_str(), stdout);
  } else {
    std::fputs(FormatReport(report).c_str(), stdout);
  }
  return 0;
}

int RunLocalCertify(const CertifyArgs& a) {
  const auto start = std::chrono::steady_clock::now();
  // An ONNX file carries no layout of its own unless `scoe export` wrote
  // it: --layout names the domain it plays on.
  std::optional<FactoryLayout> onnx_layout;
  if (!a.agent.onnx_path.empty() && !a.layout.layout_path.empty()) {
    auto given = a.layout.Load();
    if (!given.ok()) return Fail(given.status());
    onnx_layout = std::move(*given);
  }
  auto loaded = a.agent.Load(onnx_layout ? &*onnx_layout : nullptr);
  if (!loaded.ok()) return Fail(loaded.status());
  const Model& model = *loaded;
  auto layout = ModelLayout(a, model);
  if (!layout.ok()) return Fail(layout.status());
  auto net = NetworkFromModel(model, *layout);
  if (!net.ok()) {
    return Fail(absl::InvalidArgumentError(absl::StrCat(
        "model '", a.agent.path(), "': ", net.status().message())));
  }
  const int threads = a.threads.value_or(
      std::max(1, static_cast<int>(std::thread::hardware_concurrency())));

  // The hardest.csv is read first: a bad file fails fast (its ids are
  // checked once the space is enumerated).
  std::vector<uint64_t> hardest;
  std::string hardest_path = a.hardest, hardest_text;
  if (!hardest_path.empty()) {
    std::error_code ec;
    if (std::filesystem::is_directory(hardest_path, ec)) {
      hardest_path += "/hardest.csv";
    }
    auto text = ReadFile(hardest_path);
    if (!text.ok()) return Fail(text.status());
    auto parsed = ParseHardestCsv(*layout, *text, hardest_path);
    if (!parsed.ok()) return Fail(parsed.status());
    hardest = std::move(*parsed);
    hardest_text = std::move(*text);
  }
  std::vector<uint64_t> members;
  std::string members_path = a.members;
  if (!members_path.empty()) {
    std::error_code ec;
    if (std::filesystem::is_directory(members_path, ec)) {
      // A results directory: its curriculum buffer, else the GA's
      // population (written with eval.audit_every).
      const std::string buffer = members_path + "/buffer.csv";
      members_path = std::filesystem::exists(buffer, ec)
                         ? buffer
                         : members_path + "/population.csv";
    }
    auto text = ReadFile(members_path);
    if (!text.ok()) return Fail(text.status());
    auto parsed = ParseMembersCsv(*layout, *text, members_path);
    if (!parsed.ok()) return Fail(parsed.status());
    members = std::move(*parsed);
  }

  auto t = std::chrono::steady_clock::now();
  auto enumerated = EnumerateWholeSpace(*layout);
  if (!enumerated.ok()) return Fail(enumerated.status());
  const std::vector<uint64_t> masks = std::move(*enumerated);
  const ScenarioIndex index = ScenarioIndex::FromEnumeration(*layout, masks);
  const double enumerate_seconds = Since(t);
  if (!hardest.empty()) {
    auto ids = ParseHardestCsv(*layout, hardest_text, hardest_path, &index);
    if (!ids.ok()) return Fail(ids.status());
  }
  t = std::chrono::steady_clock::now();
  std::string optima_source;
  auto optima = Optima(a, *layout, masks, threads, &optima_source);
  if (!optima.ok()) return Fail(optima.status());
  const double optima_seconds = Since(t);
  t = std::chrono::steady_clock::now();
  const std::vector<EpisodeOutcome> outcomes = EvaluateAll(
      *layout, *net, masks, threads, a.batch.value_or(500), ProgressDisplay());
  const double agent_seconds = Since(t);

  CertifyReport report = BuildReport(*layout, masks, *optima, outcomes,
                                     a.worst.value_or(10), &index);
  report.set_model(a.agent.path());
  report.set_model_version(model.version());
  report.set_model_episodes(model.episodes());
  if (!hardest.empty()) {
    auto check =
        CheckHardest(*layout, masks, *optima, outcomes, hardest, &index);
    if (!check.ok()) return Fail(check.status());
    check->set_source(hardest_path);
    *report.mutable_hardest() = std::move(*check);
  }
  if (!members.empty()) {
    auto check = CheckMembers(*layout, masks, *optima, outcomes, members);
    if (!check.ok()) return Fail(check.status());
    check->set_source(members_path);
    *report.mutable_members() = std::move(*check);
  }
  CertifyTiming* timing = report.mutable_timing();
  timing->set_enumerate_seconds(enumerate_seconds);
  timing->set_optima_seconds(optima_seconds);
  timing->set_agent_seconds(agent_seconds);
  timing->set_optima_source(optima_source);
  timing->set_threads(threads);
  timing->set_total_seconds(Since(start));
  return PrintReport(report, a.json);
}

// `scoe certify --server`: the file uploaded as a certify job (mode
// "certify"), which the server validates and the fleet's evaluators run;
// waits for it like `scoe watch` and prints the report local certify would
// (its figures are the same; the timing is the job's), or with --detach
// prints the job id.
int RunRemoteCertify(const CertifyArgs& a) {
  if (!a.hardest.empty() || !a.members.empty() || a.worst || a.threads ||
      a.batch || a.cache_dir || a.no_cache) {
    return Fail(absl::InvalidArgumentError(
        "--hardest, --members, --worst, --threads, --batch, --cache-dir and "
        "--no-cache are for a local certify (leave out --server); a certify "
        "job lists the 10 worst scenarios"));
  }
  JobSpec spec;
  spec.set_mode("certify");
  spec.set_name(absl::StrCat("certify ", a.agent.path()));
  const std::string& path = a.agent.path();
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) {
    return Fail(absl::NotFoundError(
        absl::StrCat("cannot read '", path, "': ", ec.message())));
  }
  if (size > kMaxCertifyUploadBytes) {
    return Fail(absl::InvalidArgumentError(absl::StrFormat(
        "'%s': %d bytes, over the limit of a certify upload (%d bytes)", path,
        size, kMaxCertifyUploadBytes)));
  }
  if (!a.agent.onnx_path.empty()) {
    // The bytes as they are: the server imports and checks them.
    auto bytes = ReadFile(path);
    if (!bytes.ok()) return Fail(bytes.status());
    spec.set_certify_onnx(*std::move(bytes));
    if (!a.layout.layout_path.empty()) {
      auto given = a.layout.Load();
      if (!given.ok()) return Fail(given.status());
      *spec.mutable_layout() = given->source;
    }
  } else {
    auto model = a.agent.Load();
    if (!model.ok()) return Fail(model.status());
    auto layout = ModelLayout(a, *model);
    if (!layout.ok()) return Fail(layout.status());
    *spec.mutable_certify_model() = *std::move(model);
  }
  auto conn = Connection::Open(a.remote);
  if (!conn.ok()) return Fail(conn.status());
  v1::SubmitRequest req;
  *req.mutable_spec() = std::move(spec);
  v1::SubmitResponse resp;
  // The server solves (or loads) the optima of the layout once per process.
  if (auto s = conn->Call(&v1::JobService::Stub::Submit, req, &resp,
                          absl::Minutes(10));
      !s.ok()) {
    return Fail(s);
  }
  if (a.detach) {
    std::fprintf(stderr,
                 "submitted certify job (follow it with `scoe watch %s`)\n",
                 resp.job_id().c_str());
    std::printf("%s\n", resp.job_id().c_str());
    return 0;
  }
  std::fprintf(stderr, "submitted certify job %s\n", resp.job_id().c_str());
  // The job's end goes to stderr: stdout is the report alone, as local
  // certify's is.
  const int watched =
      WatchJob(a.remote, resp.job_id(), a.reconnect_seconds, stderr);
  if (watched != 0) return watched;
  v1::FetchResultsRequest fetch;
  fetch.set_job_id(resp.job_id());
  v1::FetchResultsResponse files;
  if (auto s = conn->Call(&v1::JobService::Stub::FetchResults, fetch, &files,
                          absl::Seconds(60));
      !s.ok()) {
    return Fail(s);
  }
  for (const v1::ResultFile& f : files.files()) {
    if (f.name() != kCertifyFile) continue;
    CertifyReport report;
    if (!report.ParseFromString(f.content())) {
      return Fail(absl::DataLossError(absl::StrCat(
          "job ", resp.job_id(), ": certify.pb is not a CertifyReport")));
    }
    report.set_model(path);
    v1::GetJobRequest get;
    get.set_job_id(resp.job_id());
    v1::JobStatus st;
    if (conn->Call(&v1::JobService::Stub::Get, get, &st, absl::Seconds(10))
            .ok()) {
      std::fprintf(stderr,
                   "job %s: %lld certify units on the service's evaluators, "
                   "wall %.1fs\n",
                   st.job_id().c_str(),
                   static_cast<long long>(st.units_completed()),
                   st.wall_seconds());
    }
    return PrintReport(report, a.json);
  }
  return Fail(absl::NotFoundError(absl::StrCat(
      "job ", resp.job_id(), " succeeded without a certify.pb result")));
}

int RunCertify(const CertifyArgs& a) {
  return a.detach ? Fail(absl::InvalidArgumentError(
                        "--detach submits a certify job: it needs --server"))
                  : RunLocalCertify(a);
}

}  // namespace

void AddCertifyCommands(CLI::App& app) {
  auto a = std::make_shared<CertifyArgs>();
  auto* cmd = app.add_subcommand(
      "certify",
      "Play a model's greedy agent on every valid scenario of its layout "
      "against the exact optimum: success rate, score and optimality-gap "
      "distributions, the worst scenarios");
  a->agent.Add(cmd);
  cmd->add_option("--layout", a->layout.layout_path,
                  "Layout textproto; must be the model's own (default: the "
                  "model's; for an ONNX file without a stored layout, the "
                  "domain it plays on, default the shipped layout)");
  cmd->add_flag("--json", a->json,
                "Print the report as JSON (a scoe.CertifyReport) instead of a "
                "table");
  flags::AddNumber(cmd, "--worst", &a->worst, 0, 100000,
                   "How many of the worst scenarios to list, 0..100000 "
                   "(default 10)");
  flags::AddNumber(cmd, "--threads", &a->threads, 1, 1024,
                   "Worker threads, 1..1024 (default: all cores)");
  flags::AddNumber(cmd, "--batch", &a->batch, 1, 10000,
                   "Episodes stepped in lockstep per thread, 1..10000 "
                   "(default 500)");
  cmd->add_option("--hardest", a->hardest,
                  "A results directory's hardest.csv (or the directory): "
                  "how many of its scenarios are among the worst 1%, and "
                  "the rank of each");
  cmd->add_option("--members", a->members,
                  "A results directory's buffer.csv or population.csv (or "
                  "the directory; any CSV with a quoted scenario column): "
                  "how many of the agent's true worst 1% it holds");
  cmd->add_option_function<std::string>(
      "--cache-dir", [a](const std::string& dir) { a->cache_dir = dir; },
      "Where the optima of each layout are cached (default "
      "$XDG_CACHE_HOME/scoe, else ~/.cache/scoe)");
  cmd->add_flag("--no-cache", a->no_cache,
                "Neither read nor write the optima cache");
  a->remote.Add(cmd, /*server_env=*/false);
  cmd->add_flag("--detach", a->detach,
                "With --server: print the job's id and return instead of "
                "waiting for its report");
  flags::AddNumber(cmd, "--reconnect-seconds", &a->reconnect_seconds, 0.0,
                   86400.0,
                   "With --server: how long to keep reconnecting to a lost "
                   "server while waiting (default 120)");
  CLI::Option* server = cmd->get_option("--server");
  SetRunner(cmd, [a, server]() {
    return server->count() > 0 ? RunRemoteCertify(*a) : RunCertify(*a);
  });
}

}  // namespace scoe::cli
