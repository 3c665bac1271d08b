#include "server/lab/lab_api.h"

#include <string>
#include <vector>

#include "absl/strings/numbers.h"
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

// The random partner of job `id` in a sweep with a "mode" axis: the job
// whose values equal id's on every other axis, with mode "random". Empty if
// there is none (or `id` is the random one).
void FindPartner(Hub& hub, const std::string& id, std::string* partner,
                 std::string* label) {
  const v1::ListSweepsResponse all = hub.ListSweeps();
  for (const v1::SweepStatus& st : all.sweeps()) {
    const SweepRecord& rec = st.sweep();
    int mode = -1;
    for (int f = 0; f < rec.fields_size(); ++f) {
      if (rec.fields(f) == "mode") mode = f;
    }
    if (mode < 0) continue;
    const SweepJobRecord* self = nullptr;
    for (const SweepJobRecord& j : rec.jobs()) {
      if (j.job_id() == id) self = &j;
    }
    if (self == nullptr || self->values_size() <= mode ||
        self->values(mode) == "random") {
      continue;
    }
    for (const SweepJobRecord& j : rec.jobs()) {
      if (j.values_size() != self->values_size() ||
          j.values(mode) != "random") {
        continue;
      }
      bool same = true;
      for (int f = 0; f < j.values_size(); ++f) {
        if (f != mode && j.values(f) != self->values(f)) same = false;
      }
      if (same) {
        *partner = j.job_id();
        *label = j.label();
        return;
      }
    }
  }
}

HttpAnswer Curve(Hub& hub, const std::string& id) {
  auto p = hub.Progress(id);
  if (!p.ok()) return Error(p.status());
  v1::LabCurve c;
  c.set_job_id(id);
  *c.mutable_points() = p->curve();
  *c.mutable_rounds() = p->rounds();
  std::string partner, label;
  FindPartner(hub, id, &partner, &label);
  if (!partner.empty()) {
    if (auto q = hub.Progress(partner); q.ok()) {
      c.set_partner_job_id(partner);
      c.set_partner_label(label);
      *c.mutable_partner_points() = q->curve();
    }
  }
  return Json(c);
}

// The value of `name` in a query string ("a=1&b=2"), URL-decoded; empty if
// absent.
std::string QueryValue(const std::string& query, absl::string_view name) {
  for (absl::string_view kv : absl::StrSplit(query, '&')) {
    const size_t eq = kv.find('=');
    if (kv.substr(0, eq) != name) continue;
    if (eq == absl::string_view::npos) return "";
    std::string out;
    const absl::string_view v = kv.substr(eq + 1);
    for (size_t i = 0; i < v.size(); ++i) {
      int hex = 0;
      if (v[i] == '%' && i + 2 < v.size() &&
          absl::SimpleHexAtoi(v.substr(i + 1, 2), &hex)) {
        out += static_cast<char>(hex);
        i += 2;
      } else {
        out += v[i] == '+' ? ' ' : v[i];
      }
    }
    return out;
  }
  return "";
}

template <typename T>
HttpAnswer JsonOr(const absl::StatusOr<T>& r) {
  return r.ok() ? Json(*r) : Error(r.status());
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

HttpAnswer ServeApi(Hub& hub, LabViews& views, const std::string& method,
                    const std::string& path, const std::string& query) {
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
    if (n == 3 && parts[2] == "population") {
      return JsonOr(views.Population(parts[1]));
    }
    if (n == 3 && parts[2] == "episode") {
      return JsonOr(views.Episode(parts[1], QueryValue(query, "scenario")));
    }
    if (n == 3 && parts[2] == "certify") return JsonOr(views.Certify(parts[1]));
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
