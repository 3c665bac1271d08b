#include "common/experiment/sweep.h"

#include <cstdint>
#include <limits>
#include <map>
#include <type_traits>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "common/base/content_hash.h"
#include "common/base/number_text.h"
#include "common/base/text_proto.h"
#include "common/domain/layout.h"
#include "common/evolution/job_spec.h"
#include "google/protobuf/descriptor.h"

namespace scoe {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::Reflection;

// A JobSpec field named by a dotted path: the message fields leading to it,
// then the scalar field itself.
struct FieldPath {
  std::string text;
  std::vector<const FieldDescriptor*> chain;
  const FieldDescriptor* leaf() const { return chain.back(); }
};

std::string FieldNames(const Descriptor* d) {
  std::vector<std::string> names;
  for (int i = 0; i < d->field_count(); ++i)
    names.push_back(d->field(i)->name());
  return absl::StrJoin(names, ", ");
}

absl::StatusOr<FieldPath> ResolvePath(absl::string_view text, int axis) {
  FieldPath path;
  path.text = std::string(text);
  if (text.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("axis ", axis,
                     ": `field` is empty (name a JobSpec field by its "
                     "dotted path, e.g. seed or ga.mu)"));
  }
  const Descriptor* d = JobSpec::descriptor();
  std::string where;
  const std::vector<std::string> parts = absl::StrSplit(text, '.');
  for (size_t i = 0; i < parts.size(); ++i) {
    const FieldDescriptor* f = d->FindFieldByName(parts[i]);
    const std::string owner = where.empty() ? "JobSpec" : where;
    if (f == nullptr) {
      return absl::InvalidArgumentError(
          absl::StrCat("axis ", text, ": ", owner, " has no field '", parts[i],
                       "' (fields: ", FieldNames(d), ")"));
    }
    where = where.empty() ? f->name() : absl::StrCat(where, ".", f->name());
    if (f->is_repeated()) {
      return absl::InvalidArgumentError(
          absl::StrCat("axis ", text, ": ", where,
                       " is a repeated field (an axis sets one value)"));
    }
    path.chain.push_back(f);
    const bool message = f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE;
    if (i + 1 < parts.size() && !message) {
      return absl::InvalidArgumentError(absl::StrCat(
          "axis ", text, ": ", where, " is not a message (it has no fields)"));
    }
    if (i + 1 == parts.size() && message) {
      return absl::InvalidArgumentError(absl::StrCat(
          "axis ", text, ": ", where, " is a message; name one of its fields: ",
          where, ".<field> (", FieldNames(f->message_type()), ")"));
    }
    if (message) d = f->message_type();
  }
  return path;
}

// The shortest %g text that reads back as exactly `v`.
template <typename T>
std::string ShortestText(T v) {
  const int max_digits = std::is_same_v<T, float> ? 9 : 17;
  std::string s;
  for (int p = 1; p <= max_digits; ++p) {
    s = absl::StrFormat("%.*g", p, v);
    T back;
    bool ok;
    if constexpr (std::is_same_v<T, float>) {
      ok = absl::SimpleAtof(s, &back);
    } else {
      ok = absl::SimpleAtod(s, &back);
    }
    if (ok && back == v) break;
  }
  return s;
}

template <typename T>
absl::StatusOr<T> ParseOfType(const std::string& what, absl::string_view text) {
  return flags::ParseNumber<T>(what, text, std::numeric_limits<T>::lowest(),
                               std::numeric_limits<T>::max());
}

// Parses `text` as a value of `path`'s field, sets it in `root` (creating the
// messages on the way) and stores the value's canonical text.
absl::Status SetFromText(const FieldPath& path, absl::string_view text,
                         Message* root, std::string* canonical) {
  Message* m = root;
  for (size_t i = 0; i + 1 < path.chain.size(); ++i)
    m = m->GetReflection()->MutableMessage(m, path.chain[i]);
  const Reflection* r = m->GetReflection();
  const FieldDescriptor* f = path.leaf();
  const std::string what = absl::StrCat("axis ", path.text);
#define SCOE_SET_NUMBER(T, Setter, Canon) \
  {                                       \
    auto v = ParseOfType<T>(what, text);  \
    if (!v.ok()) return v.status();       \
    r->Setter(m, f, *v);                  \
    *canonical = Canon(*v);               \
    return absl::OkStatus();              \
  }
  auto as_int = [](auto v) { return absl::StrCat(v); };
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32:
      SCOE_SET_NUMBER(int32_t, SetInt32, as_int);
    case FieldDescriptor::CPPTYPE_INT64:
      SCOE_SET_NUMBER(int64_t, SetInt64, as_int);
    case FieldDescriptor::CPPTYPE_UINT32:
      SCOE_SET_NUMBER(uint32_t, SetUInt32, as_int);
    case FieldDescriptor::CPPTYPE_UINT64:
      SCOE_SET_NUMBER(uint64_t, SetUInt64, as_int);
    case FieldDescriptor::CPPTYPE_FLOAT:
      SCOE_SET_NUMBER(float, SetFloat, ShortestText<float>);
    case FieldDescriptor::CPPTYPE_DOUBLE:
      SCOE_SET_NUMBER(double, SetDouble, ShortestText<double>);
    case FieldDescriptor::CPPTYPE_BOOL:
      if (text != "true" && text != "false") {
        return absl::InvalidArgumentError(absl::StrCat(
            what, ": '", text, "' is not a bool (allowed true, false)"));
      }
      r->SetBool(m, f, text == "true");
      *canonical = std::string(text);
      return absl::OkStatus();
    case FieldDescriptor::CPPTYPE_STRING:
      r->SetString(m, f, std::string(text));
      *canonical = std::string(text);
      return absl::OkStatus();
    case FieldDescriptor::CPPTYPE_ENUM: {
      const auto* v = f->enum_type()->FindValueByName(std::string(text));
      if (v == nullptr) {
        std::vector<std::string> names;
        for (int i = 0; i < f->enum_type()->value_count(); ++i)
          names.push_back(f->enum_type()->value(i)->name());
        return absl::InvalidArgumentError(absl::StrCat(
            what, ": '", text, "' is not one of ", absl::StrJoin(names, ", ")));
      }
      r->SetEnum(m, f, v);
      *canonical = std::string(text);
      return absl::OkStatus();
    }
    case FieldDescriptor::CPPTYPE_MESSAGE:
      break;  // ResolvePath refuses message leaves
  }
#undef SCOE_SET_NUMBER
  return absl::InternalError(absl::StrCat(what, ": unsupported field type"));
}

std::string Int128Text(unsigned __int128 v) {
  std::string digits;
  do {
    digits.insert(digits.begin(), static_cast<char>('0' + v % 10));
    v /= 10;
  } while (v != 0);
  return digits;
}

bool IsIntegerField(const FieldDescriptor* f) {
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32:
    case FieldDescriptor::CPPTYPE_INT64:
    case FieldDescriptor::CPPTYPE_UINT32:
    case FieldDescriptor::CPPTYPE_UINT64:
      return true;
    default:
      return false;
  }
}

// The value texts of an axis: its list, or its range written out.
absl::StatusOr<std::vector<std::string>> AxisTexts(const SweepAxis& axis,
                                                   const FieldPath& path,
                                                   int max_jobs) {
  const std::string& name = path.text;
  if (axis.has_range() && !axis.values().empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("axis ", name, ": give `values` or `range`, not both"));
  }
  if (!axis.has_range()) {
    if (axis.values().empty()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "axis ", name,
          ": no values (give values: [\"a\", \"b\"] or range { from: 1 to: 5 "
          "})"));
    }
    if (axis.values_size() > max_jobs) {
      return absl::InvalidArgumentError(
          absl::StrCat("axis ", name, ": ", axis.values_size(),
                       " values (a sweep has at most ", max_jobs, " jobs)"));
    }
    return std::vector<std::string>(axis.values().begin(), axis.values().end());
  }
  const IntRange& r = axis.range();
  if (!IsIntegerField(path.leaf())) {
    return absl::InvalidArgumentError(absl::StrCat(
        "axis ", name, ": a range needs an integer field (", name, " is ",
        path.leaf()->type_name(), "); list its values instead"));
  }
  const int64_t step = r.has_step() ? r.step() : 1;
  if (step < 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "axis ", name, ": range step ", step, " is out of range (allowed 1 to ",
        std::numeric_limits<int64_t>::max(), ")"));
  }
  if (r.to() < r.from()) {
    return absl::InvalidArgumentError(
        absl::StrCat("axis ", name, ": range ", r.from(), "..", r.to(),
                     " is empty (`to` must be at least `from`)"));
  }
  const __int128 count = (static_cast<__int128>(r.to()) - r.from()) / step + 1;
  if (count > max_jobs) {
    return absl::InvalidArgumentError(
        absl::StrCat("axis ", name, ": range ", r.from(), "..", r.to(), " has ",
                     Int128Text(count), " values (a sweep has at most ",
                     max_jobs, " jobs)"));
  }
  std::vector<std::string> texts;
  for (__int128 v = r.from(); v <= r.to(); v += step)
    texts.push_back(absl::StrCat(static_cast<int64_t>(v)));
  return texts;
}

bool SafeLabelByte(unsigned char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
         (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '+' || c == '-';
}

}  // namespace

std::string SweepLabel(const std::vector<std::string>& fields,
                       const std::vector<std::string>& values) {
  std::string out;
  for (size_t i = 0; i < fields.size() && i < values.size(); ++i) {
    if (i > 0) out += ',';
    absl::StrAppend(&out, fields[i], "=");
    for (unsigned char c : values[i]) {
      if (SafeLabelByte(c)) {
        out += static_cast<char>(c);
      } else {
        absl::StrAppendFormat(&out, "%%%02X", c);
      }
    }
  }
  return out;
}

std::string JobIdentityBytes(const JobSpec& spec) {
  JobSpec s = spec;
  s.clear_name();
  return DeterministicBytes(s);
}

std::string JobIdOf(const JobSpec& spec) {
  return Sha256Hex(JobIdentityBytes(spec)).substr(0, 16);
}

std::string SweepIdOf(const std::vector<SweepJob>& jobs) {
  std::string lines;
  for (const SweepJob& j : jobs)
    absl::StrAppend(&lines, j.label, " ", j.id, "\n");
  return absl::StrCat("s", Sha256Hex(lines).substr(0, 16));
}

absl::StatusOr<ExpandedSweep> ExpandSweep(const SweepSpec& spec, int max_jobs) {
  if (spec.axes().empty()) {
    return absl::InvalidArgumentError(
        "a sweep needs at least one axis (axes { field: \"seed\" range { "
        "from: 1 to: 5 } })");
  }
  if (spec.axes_size() > kMaxSweepAxes) {
    return absl::InvalidArgumentError(
        absl::StrCat("the sweep has ", spec.axes_size(), " axes (at most ",
                     kMaxSweepAxes, ")"));
  }
  ExpandedSweep out;
  std::vector<FieldPath> paths;
  // values[a][k]: the canonical text of value k of axis a.
  std::vector<std::vector<std::string>> values;
  std::map<std::string, int> axis_of;
  uint64_t jobs = 1;
  std::vector<std::string> sizes;
  for (int a = 0; a < spec.axes_size(); ++a) {
    const SweepAxis& axis = spec.axes(a);
    auto path = ResolvePath(axis.field(), a + 1);
    if (!path.ok()) return path.status();
    if (auto [it, fresh] = axis_of.emplace(path->text, a + 1); !fresh) {
      return absl::InvalidArgumentError(
          absl::StrCat("axis ", path->text, ": the field is already axis ",
                       it->second, " (each field can be one axis only)"));
    }
    auto texts = AxisTexts(axis, *path, max_jobs);
    if (!texts.ok()) return texts.status();
    std::vector<std::string> canon;
    std::map<std::string, std::string> seen;  // canonical -> as written
    for (const std::string& t : *texts) {
      JobSpec scratch;
      std::string c;
      if (auto s = SetFromText(*path, t, &scratch, &c); !s.ok()) return s;
      if (auto [it, fresh] = seen.emplace(c, t); !fresh) {
        return absl::InvalidArgumentError(
            absl::StrCat("axis ", path->text, ": the value '", t, "' repeats '",
                         it->second, "' (each value once)"));
      }
      canon.push_back(std::move(c));
    }
    jobs *= canon.size();  // <= max_jobs^2 before the check below: no overflow
    sizes.push_back(absl::StrCat(canon.size()));
    if (jobs > static_cast<uint64_t>(max_jobs)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "the axes give ", a + 1 < spec.axes_size() ? "at least " : "", jobs,
          " jobs (", absl::StrJoin(sizes, " x "),
          a + 1 < spec.axes_size() ? " x ..." : "", "); a sweep has at most ",
          max_jobs));
    }
    out.fields.push_back(path->text);
    paths.push_back(*std::move(path));
    values.push_back(std::move(canon));
  }

  JobSpec base = spec.base();
  // An axis inside the layout changes the shipped layout, not an empty one.
  if (!base.has_layout()) {
    for (const std::string& f : out.fields) {
      if (absl::StartsWith(f, "layout.")) {
        *base.mutable_layout() = DefaultLayout().source;
        break;
      }
    }
  }
  std::map<std::string, int> job_of_id;
  const int n = static_cast<int>(jobs);
  for (int j = 0; j < n; ++j) {
    SweepJob job;
    JobSpec s = base;
    // Mixed radix, the last axis fastest.
    int rest = j;
    job.values.resize(paths.size());
    for (int a = static_cast<int>(paths.size()) - 1; a >= 0; --a) {
      const int k = rest % static_cast<int>(values[a].size());
      rest /= static_cast<int>(values[a].size());
      job.values[a] = values[a][k];
    }
    for (size_t a = 0; a < paths.size(); ++a) {
      std::string unused;
      if (auto st = SetFromText(paths[a], job.values[a], &s, &unused);
          !st.ok()) {
        return st;  // a canonical text always parses back
      }
    }
    job.label = SweepLabel(out.fields, job.values);
    const std::string where =
        absl::StrCat("job ", j + 1, " of ", n, " (", job.label, ")");
    if (job.label.size() > static_cast<size_t>(kMaxSweepLabelBytes)) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": its label is ", job.label.size(),
                       " bytes (at most ", kMaxSweepLabelBytes,
                       ", it names the job's results directory); "
                       "use shorter values"));
    }
    if (s.name().empty()) {
      s.set_name(spec.name().empty()
                     ? job.label
                     : absl::StrCat(spec.name(), " ", job.label));
    }
    auto resolved = ResolveJobSpec(s);
    if (!resolved.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": ", resolved.status().message()));
    }
    job.spec = *std::move(resolved);
    job.id = JobIdOf(job.spec);
    if (auto [it, fresh] = job_of_id.emplace(job.id, j); !fresh) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, " and job ", it->second + 1, " (", out.jobs[it->second].label,
          ") resolve to the same spec (job id ", job.id,
          "): an axis value that changes nothing?"));
    }
    out.jobs.push_back(std::move(job));
  }
  out.id = SweepIdOf(out.jobs);
  return out;
}

absl::StatusOr<SweepSpec> ReadSweepSpec(const std::string& path) {
  SweepSpec spec;
  if (auto s = ReadTextProto(path, &spec); !s.ok()) return s;
  return spec;
}

}  // namespace scoe
