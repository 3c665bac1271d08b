// Fuzzes ONNX files the way `scoe certify --onnx` takes them: ModelFromOnnx
// (libonnx's parser, checker and shape inference, then the mapping onto the
// project's network) with the layout stored in the file or the default one.
// Invariants: a refusal is InvalidArgument with a message (libonnx's
// exceptions included: none escapes); an accepted model is one
// NetworkFromModel takes, on its own layout, and runs a forward pass on the
// layout's start observation. Run with a malloc limit: a small file must not
// make the importer allocate a large network.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "absl/strings/string_view.h"
#include "common/domain/layout.h"
#include "common/domain/smart_factory.h"
#include "common/interop/onnx_import.h"
#include "common/learner/dqn.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace scoe;
  auto model = ModelFromOnnx(
      absl::string_view(reinterpret_cast<const char*>(data), size));
  if (!model.ok()) {
    fuzz::ExpectRefusal(model.status(), {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  auto layout = LayoutFromProto(model->layout());
  FUZZ_CHECK(layout.ok());
  auto net = NetworkFromModel(*model, *layout);
  FUZZ_CHECK(net.ok());
  FUZZ_CHECK(net->config().outputs == kNumActions);
  const Factory factory(*layout, uint64_t{0});
  std::vector<float> obs(net->input_size());
  FUZZ_CHECK(net->input_size() == kObservationPlanes * layout->num_cells);
  factory.WriteObservation(factory.Initial(), obs.data());
  std::vector<float> q(kNumActions);
  net->Forward(obs, 1, absl::MakeSpan(q));
  return 0;
}
