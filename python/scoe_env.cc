// scoe_env: the smart factory as a Python module, in Gymnasium's API shape
// (docs/python.md). It wraps the C++ environment (SmartFactoryEnv), the
// scenario space and ids (ScenarioSpace, ScenarioIndex), the exact planner
// (Solver) and the ASCII render; it adds no rule of its own. Every
// absl::Status becomes a Python exception in one place, ThrowIfError: an
// InvalidArgument or OutOfRange is a ValueError naming what is wrong, any
// other code a RuntimeError.
//
// Objects are used under the GIL, so from one Python thread at a time; an
// environment shares its ScenarioSpace (layout, id index, planner) with every
// other environment built on it.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/render.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index.h"
#include "common/domain/smart_factory.h"
#include "common/domain/solver.h"

namespace py = pybind11;

namespace scoe::python {
namespace {

void ThrowIfError(const absl::Status& status) {
  if (status.ok()) return;
  const std::string message(status.message());
  if (absl::IsInvalidArgument(status) || absl::IsOutOfRange(status)) {
    throw py::value_error(message);
  }
  throw std::runtime_error(message);
}

std::string TypeName(const py::handle& h) {
  return py::str(py::type::handle_of(h).attr("__name__"));
}

// The integer value of an object with __index__ (int, numpy integers), or a
// ValueError naming `what` when it does not fit 64 bits.
int64_t IndexValue(const py::handle& h, const char* what) {
  const auto index = py::reinterpret_steal<py::object>(PyNumber_Index(h.ptr()));
  if (!index) throw py::error_already_set();
  int overflow = 0;
  const long long v = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
  if (overflow != 0) {
    throw py::value_error(absl::StrCat(what, ": ", std::string(py::str(h)),
                                       " does not fit 64 bits"));
  }
  return v;
}

template <typename T>
T ValueOrThrow(absl::StatusOr<T> v) {
  ThrowIfError(v.status());
  return *std::move(v);
}

// The stream `reset` samples scenarios from: the one `scoe scenario sample
// --seed S` draws from, so reset(seed=S) starts with its first line.
Rng SampleStream(uint64_t seed) { return Rng::Derive(seed, "scenario-sample"); }

// Gymnasium's Discrete(n): actions 0 .. n-1.
struct Discrete {
  int64_t n = 0;
};

// Gymnasium's Box: every observation has this shape and dtype, its values
// within [low, high].
struct Box {
  std::vector<int64_t> shape;
  float low = 0;
  float high = 0;
};

struct Optimum {
  int score = 0;
  int moves = 0;
  std::vector<int> plan;
};

// A layout's scenarios: validity, sampling, ids, the canonical text form, the
// exact optimum. The id index (an enumeration of the whole space, about a
// tenth of a second for the default layout) is built on first use.
class SpaceHandle {
 public:
  explicit SpaceHandle(FactoryLayout layout)
      : layout_(std::make_unique<FactoryLayout>(std::move(layout))),
        space_(*layout_),
        solver_(*layout_) {}

  const FactoryLayout& layout() const { return *layout_; }
  const ScenarioSpace& space() const { return space_; }

  const ScenarioIndex& index() {
    if (!index_) {
      index_ = std::make_unique<ScenarioIndex>(
          ValueOrThrow(ScenarioIndex::Build(*layout_)));
    }
    return *index_;
  }

  // A valid scenario from its text form ("x,y;x,y;x,y;x,y", any cell
  // order), in canonical form.
  Scenario Parse(const std::string& text) const {
    const Scenario s = ValueOrThrow(ParseScenario(*layout_, text));
    if (const absl::Status st = space_.Check(s); !st.ok()) {
      throw py::value_error(
          absl::StrCat("scenario \"", text, "\" is not valid: ", st.message()));
    }
    return s.Canonical();
  }
  Scenario FromId(int64_t id) {
    return ScenarioFromMask(ValueOrThrow(index().MaskOf(id)));
  }
  // An id or a text form, as Python passes either.
  Scenario FromObject(const py::handle& scenario) {
    if (py::isinstance<py::str>(scenario)) {
      return Parse(scenario.cast<std::string>());
    }
    if (py::isinstance<py::bool_>(scenario) ||
        !py::hasattr(scenario, "__index__")) {
      throw py::type_error(absl::StrCat(
          "scenario: expected an id (int) or the text form \"x,y;x,y;...\", "
          "got ",
          TypeName(scenario)));
    }
    return FromId(IndexValue(scenario, "scenario"));
  }
  int64_t IdOf(const Scenario& s) { return ValueOrThrow(index().IdOf(s)); }
  std::string Text(const Scenario& s) const {
    return FormatScenario(*layout_, s.Canonical());
  }
  Optimum Solve(const Scenario& s) {
    const Solution sol = ValueOrThrow(solver_.Solve(s));
    return {sol.score, sol.moves, sol.plan};
  }

 private:
  std::unique_ptr<FactoryLayout> layout_;  // Factory and the index point here
  ScenarioSpace space_;
  Solver solver_;
  std::unique_ptr<ScenarioIndex> index_;
};

std::shared_ptr<SpaceHandle> LoadSpace(const std::string& layout_path,
                                       std::optional<int> max_steps) {
  FactoryLayout layout = ValueOrThrow(LoadLayout(layout_path));
  if (max_steps) ThrowIfError(SetMaxSteps(*max_steps, &layout));
  return std::make_shared<SpaceHandle>(std::move(layout));
}

std::shared_ptr<SpaceHandle> DefaultSpace() {
  static const auto* space =
      new std::shared_ptr<SpaceHandle>(LoadSpace("", std::nullopt));
  return *space;
}

// One episode at a time on one scenario of the space. The episode's
// bookkeeping (score, whether it ended) is SmartFactoryEnv's and this
// wrapper's; the rules are the C++ environment's.
class FactoryEnv {
 public:
  explicit FactoryEnv(std::shared_ptr<SpaceHandle> space)
      : space_(space ? std::move(space) : DefaultSpace()),
        rng_(SampleStream(0)) {
    const FactoryLayout& l = space_->layout();
    obs_shape_ = {kObservationPlanes, l.rows, l.cols};
  }

  const std::shared_ptr<SpaceHandle>& space() const { return space_; }

  py::tuple Reset(std::optional<uint64_t> seed, const py::object& options) {
    if (seed) rng_ = SampleStream(*seed);
    std::optional<Scenario> chosen;
    if (!options.is_none()) {
      if (!py::isinstance<py::dict>(options)) {
        throw py::type_error(absl::StrCat(
            "options: expected a dict such as {\"scenario\": id}, got ",
            TypeName(options)));
      }
      for (const auto& [key, value] : options.cast<py::dict>()) {
        const std::string name = py::str(key);
        if (name != "scenario") {
          throw py::value_error(absl::StrCat(
              "options: unknown key '", name,
              "' (the only option is 'scenario': an id or \"x,y;x,y;...\")"));
        }
        chosen = space_->FromObject(value);
      }
    }
    const Scenario s = chosen ? *chosen : space_->space().Sample(rng_);
    env_.emplace(space_->layout(), s);
    scenario_ = s;
    score_ = 0;
    py::dict info;
    info["scenario_id"] = space_->IdOf(s);
    info["scenario"] = space_->Text(s);
    return py::make_tuple(Observation(), std::move(info));
  }

  py::tuple Step(int64_t action) {
    if (!env_) throw std::runtime_error("step: call reset() first");
    if (env_->done()) {
      throw std::runtime_error(absl::StrCat("step: the episode ended at step ",
                                            env_->state().t,
                                            "; call reset() to start another"));
    }
    if (action < 0 || action >= kNumActions) {
      throw py::value_error(absl::StrCat(
          "step: action ", action, " is out of range (allowed 0 to ",
          kNumActions - 1, ": N, E, S, W, pick-up, place)"));
    }
    const StepResult r = env_->Step(static_cast<int>(action));
    score_ += static_cast<int>(r.reward);
    const bool truncated = r.done && !r.success;
    py::dict info;
    if (r.done) {
      info["success"] = r.success;
      info["score"] = score_;
      info["steps"] = static_cast<int>(env_->state().t);
    }
    return py::make_tuple(Observation(), static_cast<double>(r.reward),
                          r.success, truncated, std::move(info));
  }

  py::array_t<float> Observation() const {
    py::array_t<float> obs(obs_shape_);
    env_->WriteObservation(absl::MakeSpan(obs.mutable_data(), obs.size()));
    return obs;
  }

  const SmartFactoryEnv& env() const {
    if (!env_) throw std::runtime_error("no episode yet: call reset() first");
    return *env_;
  }
  const Scenario& scenario() const {
    env();
    return scenario_;
  }
  Optimum SolveCurrent() { return space_->Solve(scenario()); }
  std::string Render() const {
    return scoe::Render(env().factory(), env().state());
  }

 private:
  std::shared_ptr<SpaceHandle> space_;
  Rng rng_;
  std::vector<int64_t> obs_shape_;
  std::optional<SmartFactoryEnv> env_;
  Scenario scenario_;
  int score_ = 0;  // the episode's return so far
};

}  // namespace
}  // namespace scoe::python

PYBIND11_MODULE(scoe_env, m) {
  using namespace scoe;          // NOLINT: the binding names every type
  using namespace scoe::python;  // NOLINT
  m.doc() =
      "The SCoE smart factory (a grid world) in Gymnasium's API shape: "
      "FactoryEnv, its scenario space, the exact optimum. See docs/python.md.";
  m.attr("ACTIONS") = py::str(kActionLetters);
  m.attr("NUM_PLANES") = kObservationPlanes;

  py::class_<Discrete>(m, "Discrete",
                       "Gymnasium's Discrete(n): the actions 0 .. n-1.")
      .def_readonly("n", &Discrete::n)
      .def_property_readonly("shape",
                             [](const Discrete&) { return py::tuple(); })
      .def_property_readonly(
          "dtype", [](const Discrete&) { return py::dtype::of<int64_t>(); })
      .def_property_readonly("start", [](const Discrete&) { return 0; })
      .def(
          "contains",
          [](const Discrete& d, const py::handle& x) {
            if (py::isinstance<py::bool_>(x) || !py::hasattr(x, "__index__")) {
              return false;
            }
            int overflow = 0;
            const auto index =
                py::reinterpret_steal<py::object>(PyNumber_Index(x.ptr()));
            const long long v =
                PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
            return overflow == 0 && v >= 0 && v < d.n;
          },
          py::arg("x"))
      .def("__repr__", [](const Discrete& d) {
        return absl::StrCat("Discrete(", d.n, ")");
      });

  py::class_<Box>(m, "Box",
                  "Gymnasium's Box: observations of this shape and dtype, "
                  "values in [low, high].")
      .def_property_readonly(
          "shape", [](const Box& b) { return py::tuple(py::cast(b.shape)); })
      .def_property_readonly("dtype",
                             [](const Box&) { return py::dtype::of<float>(); })
      .def_readonly("low", &Box::low)
      .def_readonly("high", &Box::high)
      .def(
          "contains",
          [](const Box& b, const py::array& x) {
            if (!x.dtype().is(py::dtype::of<float>())) return false;
            if (x.ndim() != static_cast<py::ssize_t>(b.shape.size())) {
              return false;
            }
            for (size_t i = 0; i < b.shape.size(); ++i) {
              if (x.shape(i) != b.shape[i]) return false;
            }
            const auto a =
                py::array_t<float, py::array::c_style | py::array::forcecast>(
                    x);
            const float* v = a.data();
            for (py::ssize_t i = 0; i < a.size(); ++i) {
              if (!(v[i] >= b.low && v[i] <= b.high)) return false;
            }
            return true;
          },
          py::arg("x"))
      .def("__repr__", [](const Box& b) {
        std::string dims;
        for (const int64_t d : b.shape) {
          absl::StrAppend(&dims, dims.empty() ? "" : ", ", d);
        }
        return absl::StrCat("Box(", b.low, ", ", b.high, ", (", dims,
                            "), float32)");
      });

  py::class_<Optimum>(m, "Optimum",
                      "The exact optimum of a scenario: the best score, its "
                      "moves and one optimal plan (actions 0..5).")
      .def_readonly("score", &Optimum::score)
      .def_readonly("moves", &Optimum::moves)
      .def_readonly("plan", &Optimum::plan)
      .def_property_readonly(
          "plan_text", [](const Optimum& o) { return FormatPlan(o.plan); },
          "The plan as action letters, e.g. \"E,E,S,P\" (scoe solve's form).")
      .def("__repr__", [](const Optimum& o) {
        return absl::StrCat("Optimum(score=", o.score, ", moves=", o.moves,
                            ", plan='", FormatPlan(o.plan), "')");
      });

  py::class_<SpaceHandle, std::shared_ptr<SpaceHandle>>(
      m, "ScenarioSpace",
      "The valid scenarios of a layout: count, ids (0 .. count-1, the "
      "order of `scoe certify`), sampling, the canonical text form "
      "\"x,y;x,y;x,y;x,y\", and each one's exact optimum.")
      .def(py::init(&LoadSpace), py::arg("layout") = "",
           py::arg("max_steps") = std::nullopt,
           "layout: a layout textproto file ('' the shipped default); "
           "max_steps: overrides the layout's episode length.")
      .def_property_readonly(
          "count", [](SpaceHandle& s) { return s.index().count(); },
          "How many valid scenarios (229,765 for the default layout).")
      .def("__len__", [](SpaceHandle& s) { return s.index().count(); })
      .def_property_readonly(
          "rows", [](const SpaceHandle& s) { return s.layout().rows; })
      .def_property_readonly(
          "cols", [](const SpaceHandle& s) { return s.layout().cols; })
      .def_property_readonly(
          "max_steps",
          [](const SpaceHandle& s) { return s.layout().max_steps; })
      .def(
          "scenario",
          [](SpaceHandle& s, int64_t id) { return s.Text(s.FromId(id)); },
          py::arg("id"), "The canonical text form of scenario `id`.")
      .def(
          "id",
          [](SpaceHandle& s, const std::string& text) {
            return s.IdOf(s.Parse(text));
          },
          py::arg("scenario"), "The id of a scenario given as text.")
      .def(
          "canonical",
          [](SpaceHandle& s, const std::string& text) {
            return s.Text(s.Parse(text));
          },
          py::arg("scenario"), "The canonical text form (cells sorted).")
      .def(
          "check",
          [](const SpaceHandle& s, const std::string& text) {
            const Scenario sc = ValueOrThrow(ParseScenario(s.layout(), text));
            const absl::Status st = s.space().Check(sc);
            return st.ok() ? std::string() : std::string(st.message());
          },
          py::arg("scenario"),
          "'' for a valid scenario, else the rule it breaks (ValueError for "
          "text that is not a scenario of the grid).")
      .def(
          "sample",
          [](SpaceHandle& s, uint64_t seed, int64_t count) {
            if (count < 0) {
              throw py::value_error(
                  absl::StrCat("sample: count ", count, " is negative"));
            }
            Rng rng = SampleStream(seed);
            std::vector<int64_t> ids;
            ids.reserve(count);
            for (int64_t i = 0; i < count; ++i) {
              ids.push_back(s.IdOf(s.space().Sample(rng)));
            }
            return ids;
          },
          py::arg("seed"), py::arg("count") = 1,
          "`count` ids drawn uniformly, the scenarios `scoe scenario sample "
          "--seed SEED --count COUNT` prints, in that order.")
      .def(
          "optimum",
          [](SpaceHandle& s, const py::object& scenario) {
            return s.Solve(s.FromObject(scenario));
          },
          py::arg("scenario"),
          "The exact optimum (`scoe solve`) of an id or a text form.")
      .def(
          "render",
          [](SpaceHandle& s, const py::object& scenario) {
            const Factory f(s.layout(), s.FromObject(scenario));
            return Render(f, f.Initial());
          },
          py::arg("scenario"), "The ASCII picture of a scenario's start.");

  m.def("default_space", &DefaultSpace,
        "The shipped default layout's space (one shared instance).");

  py::class_<FactoryEnv>(
      m, "FactoryEnv",
      "One episode at a time on a scenario of `space` (the default "
      "layout's if None). reset(seed=None, options=None) -> (obs, info): "
      "options={'scenario': id or text}, else a scenario drawn uniformly "
      "from the env's stream (seed 0 until a seed is given). step(action) "
      "-> (obs, reward, terminated, truncated, info): terminated when every "
      "item is finished, truncated at max_steps; at the end info has "
      "success, score (the return) and steps. obs: float32 "
      "(5, rows, cols), the planes the project's DQN sees.")
      .def(py::init<std::shared_ptr<SpaceHandle>>(), py::arg("space") = nullptr)
      .def("reset", &FactoryEnv::Reset, py::kw_only(),
           py::arg("seed") = std::nullopt, py::arg("options") = py::none())
      .def("step", &FactoryEnv::Step, py::arg("action"))
      .def("render", &FactoryEnv::Render,
           "The ASCII picture of the current state (render_mode 'ansi').")
      .def("optimum", &FactoryEnv::SolveCurrent,
           "The exact optimum of the current scenario.")
      .def("close", [](FactoryEnv&) {})
      .def_property_readonly("space", &FactoryEnv::space)
      .def_property_readonly(
          "observation_space",
          [](const FactoryEnv& e) {
            const FactoryLayout& l = e.space()->layout();
            return Box{{kObservationPlanes, l.rows, l.cols},
                       0.0f,
                       static_cast<float>(std::max(1, l.num_items))};
          })
      .def_property_readonly(
          "action_space",
          [](const FactoryEnv&) { return Discrete{kNumActions}; })
      .def_property_readonly("render_mode",
                             [](const FactoryEnv&) { return "ansi"; })
      .def_property_readonly_static("metadata",
                                    [](const py::object&) {
                                      py::dict d;
                                      d["render_modes"] =
                                          py::make_tuple("ansi");
                                      return d;
                                    })
      .def_property_readonly(
          "scenario_id",
          [](FactoryEnv& e) { return e.space()->IdOf(e.scenario()); })
      .def_property_readonly(
          "scenario",
          [](const FactoryEnv& e) { return e.space()->Text(e.scenario()); })
      .def_property_readonly(
          "t", [](const FactoryEnv& e) { return int{e.env().state().t}; },
          "Actions taken in this episode.")
      .def_property_readonly(
          "agent",
          [](const FactoryEnv& e) {
            const FactoryLayout& l = e.space()->layout();
            const int c = e.env().state().agent;
            return py::make_tuple(l.CellX(c), l.CellY(c));
          },
          "The agent's cell (x, y).")
      .def_property_readonly(
          "carried",
          [](const FactoryEnv& e) { return int{e.env().state().carried}; },
          "The carried item's index, -1 for none.")
      .def_property_readonly(
          "done", [](const FactoryEnv& e) { return e.env().done(); });
}
