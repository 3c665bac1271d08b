// `scoe certify --onnx` against `scoe certify --model` on the same model, in
// one run: what each spends from the model file's bytes to the agent's
// outcomes on every valid scenario of the layout (the import -- parsing,
// libonnx's checker and shape inference, the mapping -- or the Model's
// parse, then NetworkFromModel and EvaluateAll; the optima are the same
// cache for both and left out). The two alternate, --reps times each; the
// bench prints the median seconds and scenarios/s of each and their ratio,
// and checks that the outcomes are identical (the round trip's promise).
//
// Usage: onnx_certify_bench [--model FILE] [--reps R] [--threads T]
//                           [--batch B]
// Without --model: the `standard` preset's network on the default layout,
// Glorot-initialised from seed 1 (speed does not depend on training, the
// figures do; with --model the file's own layout is used).
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "bench/fleet.h"
#include "common/base/text_proto.h"
#include "common/domain/scenario.h"
#include "common/eval/certify.h"
#include "common/interop/onnx_export.h"
#include "common/interop/onnx_import.h"
#include "common/learner/dqn.h"

namespace {

[[noreturn]] void Die(const std::string& what) {
  scoe::bench::Die("onnx_certify_bench", what);
}

int IntFlag(const char* value, const char* name) {
  int v;
  if (value == nullptr || !absl::SimpleAtoi(value, &v) || v < 1) {
    Die(absl::StrCat(name, " needs a positive integer"));
  }
  return v;
}

scoe::Model DefaultModel() {
  auto config = scoe::DqnPreset("standard");
  if (!config.ok()) Die(std::string(config.status().message()));
  auto learner = scoe::DqnLearner::Create(*config, scoe::DefaultLayout(), 1);
  if (!learner.ok()) Die(std::string(learner.status().message()));
  return (*learner)->ExportModel();
}

bool SameOutcomes(const std::vector<scoe::EpisodeOutcome>& a,
                  const std::vector<scoe::EpisodeOutcome>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].score != b[i].score || a[i].success != b[i].success ||
        a[i].steps != b[i].steps) {
      return false;
    }
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::string model_path;
  int reps = 3, threads = 1, batch = 500;
  for (int i = 1; i < argc; ++i) {
    const char* next = i + 1 < argc ? argv[i + 1] : nullptr;
    if (std::strcmp(argv[i], "--model") == 0 && next != nullptr) {
      model_path = argv[++i];
    } else if (std::strcmp(argv[i], "--reps") == 0) {
      reps = IntFlag(next, "--reps");
      ++i;
    } else if (std::strcmp(argv[i], "--threads") == 0) {
      threads = IntFlag(next, "--threads");
      ++i;
    } else if (std::strcmp(argv[i], "--batch") == 0) {
      batch = IntFlag(next, "--batch");
      ++i;
    } else {
      Die(absl::StrCat("unknown argument ", argv[i],
                       " (usage: onnx_certify_bench [--model FILE] [--reps R] "
                       "[--threads T] [--batch B])"));
    }
  }
  scoe::Model model;
  if (model_path.empty()) {
    model = DefaultModel();
  } else if (auto s = scoe::ReadBinaryProto(model_path, &model); !s.ok()) {
    Die(std::string(s.message()));
  }
  const std::string native_bytes = model.SerializeAsString();
  auto onnx_bytes = scoe::ModelToOnnx(model);
  if (!onnx_bytes.ok()) Die(std::string(onnx_bytes.status().message()));
  auto layout = scoe::LayoutFromProto(model.layout());
  if (!layout.ok()) Die(std::string(layout.status().message()));
  const std::vector<uint64_t> masks =
      scoe::ScenarioSpace(*layout).EnumerateMasks();
  std::printf(
      "model: %s, %d parameters; ONNX file %zu bytes, Model file %zu bytes\n"
      "%zu scenarios, %d thread(s), batch %d, %d repetitions each, "
      "alternating\n",
      model_path.empty() ? "standard network, untrained" : model_path.c_str(),
      model.params_size(), onnx_bytes->size(), native_bytes.size(),
      masks.size(), threads, batch, reps);

  using Clock = std::chrono::steady_clock;
  std::vector<double> native_s, onnx_s, import_s;
  std::vector<scoe::EpisodeOutcome> first;
  for (int r = 0; r < reps; ++r) {
    for (int onnx = 0; onnx < 2; ++onnx) {
      const std::string load = scoe::bench::LoadAverage();
      const auto t0 = Clock::now();
      scoe::Model m;
      if (onnx) {
        auto imported = scoe::ModelFromOnnx(*onnx_bytes);
        if (!imported.ok()) Die(std::string(imported.status().message()));
        m = std::move(*imported);
      } else if (!m.ParseFromString(native_bytes)) {
        Die("cannot parse the Model");
      }
      const auto t1 = Clock::now();
      auto net = scoe::NetworkFromModel(m, *layout);
      if (!net.ok()) Die(std::string(net.status().message()));
      const std::vector<scoe::EpisodeOutcome> outcomes =
          scoe::EvaluateAll(*layout, *net, masks, threads, batch, nullptr);
      const double secs =
          std::chrono::duration<double>(Clock::now() - t0).count();
      (onnx ? onnx_s : native_s).push_back(secs);
      if (onnx) {
        import_s.push_back(std::chrono::duration<double>(t1 - t0).count());
      }
      if (first.empty()) {
        first = outcomes;
      } else if (!SameOutcomes(first, outcomes)) {
        Die("the ONNX round trip changed the outcomes");
      }
      std::printf("  rep %d %-6s %8.2f s  %8.0f scenarios/s  (load %s)\n",
                  r + 1, onnx ? "onnx" : "model", secs, masks.size() / secs,
                  load.c_str());
      std::fflush(stdout);
    }
  }
  const double native = scoe::bench::Median(native_s);
  const double onnx = scoe::bench::Median(onnx_s);
  int failed = 0;
  for (const auto& o : first) failed += !o.success;
  std::printf(
      "median: --model %.2f s (%.0f scenarios/s), --onnx %.2f s (%.0f "
      "scenarios/s; import %.3f s)\n"
      "ratio (onnx / model scenarios per second): %.3f\n"
      "outcomes identical in every repetition: yes (%d failed of %zu)\n",
      native, masks.size() / native, onnx, masks.size() / onnx,
      scoe::bench::Median(import_s), native / onnx, failed, masks.size());
  return 0;
}
