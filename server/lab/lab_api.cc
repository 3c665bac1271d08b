#include "server/lab/lab_api.h"

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/time.h"
#include "common/domain/layout.h"
#include "common/domain/render.h"
#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"
#include "google/protobuf/util/json_util.h"
#include "proto/lab.pb.h"

namespace scoe::lab {
namespace {

HttpAnswer Json(const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions opts;
  // Zeros and empty strings too: a page reads every field it shows.
  opts.always_print_primitive_fields = true;
  HttpAnswer a;
  if (auto s = google::protobuf::util::MessageToJsonString(m, &a.body, opts);
      !s.ok()) {
    return JsonError(500, std::string(s.message()));
  }
  return a;
}

int HttpCode(const absl::Status& s) {
  switch (s.code()) {
    case absl::StatusCode::kNotFound:
      return 404;
    case absl::StatusCode::kInvalidArgument:
      return 400;
    case absl::StatusCode::kFailedPrecondition:
      return 409;
    default:
      return 500;
  }
}

HttpAnswer Error(const absl::Status& s) {
  return JsonError(HttpCode(s), std::string(s.message()));
}

// The job's layout: the resolved spec's (the default one if it has none,
// as for a queued job of an old server).
absl::StatusOr<FactoryLayout> LayoutOf(const JobSpec& spec) {
  if (!spec.has_layout()) return DefaultLayout();
  return LayoutFromProto(spec.layout());
}

HttpAnswer Curve(Hub& hub, const std::string& id) {
  auto p = hub.Progress(id);
  if (!p.ok()) return Error(p.status());
  v1::LabCurve c;
  c.set_job_id(id);
  *c.mutable_points() = p->curve();
  *c.mutable_rounds() = p->rounds();
  return Json(c);
}

HttpAnswer Hardest(Hub& hub, const std::string& id) {
  auto p = hub.Progress(id);
  if (!p.ok()) return Error(p.status());
  auto layout = LayoutOf(p->spec());
  if (!layout.ok()) return Error(layout.status());
  v1::LabHardest h;
  h.set_job_id(id);
  h.set_rows(layout->rows);
  h.set_cols(layout->cols);
  for (const ScoredScenario& s : p->hardest()) {
    v1::LabScenario* out = h.add_scenarios();
    *out->mutable_scored() = s;
    out->set_text(FormatScenario(*layout, ScenarioFromMask(s.scenario())));
    const Factory f(*layout, s.scenario());
    out->set_svg(RenderSvg(f, f.Initial()));
  }
  return Json(h);
}

HttpAnswer Workers(Hub& hub) {
  v1::LabWorkers out;
  for (const LeaseTable::WorkerView& w : hub.Workers()) {
    v1::LabWorker* o = out.add_workers();
    o->set_worker_id(w.worker_id);
    o->set_role(w.info.role);
    o->set_name(w.info.name);
    o->set_numerics_fingerprint(w.info.numerics);
    o->set_leases_held(w.leases_held);
    o->set_last_seen_seconds_ago(absl::ToDoubleSeconds(w.since_seen));
    o->set_connected(w.connected);
  }
  return Json(out);
}

}  // namespace

HttpAnswer JsonError(int code, const std::string& message) {
  v1::LabError e;
  e.set_code(code);
  e.set_error(message);
  HttpAnswer a;
  a.code = code;
  google::protobuf::util::JsonPrintOptions opts;
  opts.always_print_primitive_fields = true;
  (void)google::protobuf::util::MessageToJsonString(e, &a.body, opts);
  return a;
}

HttpAnswer ServeApi(Hub& hub, const std::string& method,
                    const std::string& path) {
  if (method != "GET") {
    HttpAnswer a = JsonError(
        405, absl::StrCat("method ", method,
                          " not allowed: the Lab's API is read-only (GET)"));
    a.headers = "Allow: GET\r\n";
    return a;
  }
  // "/api/v1/jobs/j1/curve" -> {"jobs", "j1", "curve"}.
  const std::string prefix = "/api/v1/";
  std::vector<std::string> parts;
  if (path.compare(0, prefix.size(), prefix) == 0) {
    parts = absl::StrSplit(path.substr(prefix.size()), '/', absl::SkipEmpty());
  }
  const size_t n = parts.size();
  if (n >= 1 && parts[0] == "jobs") {
    if (n == 1) return Json(hub.List());
    if (n == 2) {
      auto st = hub.Get(parts[1]);
      return st.ok() ? Json(*st) : Error(st.status());
    }
    if (n == 3 && parts[2] == "curve") return Curve(hub, parts[1]);
    if (n == 3 && parts[2] == "hardest") return Hardest(hub, parts[1]);
  }
  if (n == 1 && parts[0] == "workers") return Workers(hub);
  if (n >= 1 && parts[0] == "sweeps") {
    if (n == 1) return Json(hub.ListSweeps());
    if (n == 2) {
      auto st = hub.GetSweep(parts[1]);
      return st.ok() ? Json(*st) : Error(st.status());
    }
  }
  return JsonError(404, absl::StrCat("no such API path: ", path));
}

}  // namespace scoe::lab
