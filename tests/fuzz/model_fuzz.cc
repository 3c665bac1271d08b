// Fuzzes scoe.Model binaries (model files, GetModel responses) the way every
// reader takes them: ParseFromArray, LayoutFromProto, NetworkFromModel.
// Invariants: a refusal is InvalidArgument with a message; an accepted model
// has exactly the network's parameter count and runs a forward pass on the
// start observation of the layout. Run with a malloc limit: a small corrupt
// file must not make the reader allocate a huge network.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/domain/layout.h"
#include "common/domain/smart_factory.h"
#include "common/learner/dqn.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace scoe;
  Model model;
  if (!model.ParseFromArray(data, static_cast<int>(size))) return 0;
  auto layout = LayoutFromProto(model.layout());
  if (!layout.ok()) {
    fuzz::ExpectRefusal(layout.status(), {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  auto net = NetworkFromModel(model, *layout);
  if (!net.ok()) {
    fuzz::ExpectRefusal(net.status(), {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  FUZZ_CHECK(net->num_params() == model.params_size());
  FUZZ_CHECK(nn::ParamCount(net->config()) == net->num_params());
  const Factory factory(*layout, uint64_t{0});
  std::vector<float> obs(net->input_size());
  FUZZ_CHECK(net->input_size() == kObservationPlanes * layout->num_cells);
  factory.WriteObservation(factory.Initial(), obs.data());
  std::vector<float> q(kNumActions);
  net->Forward(obs, 1, absl::MakeSpan(q));
  return 0;
}
