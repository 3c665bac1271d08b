// See onnx_export.h.
#include "common/interop/onnx_export.h"

#include <cstring>
#include <exception>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/base/text_proto.h"
#include "common/interop/onnx_format.h"
#include "common/learner/dqn.h"
#include "common/learner/dqn_config.h"
#include "onnx/checker.h"
#include "onnx/onnx_pb.h"

namespace scoe {
namespace {

void SetShape(onnx::ValueInfoProto* v, const std::vector<int64_t>& dims) {
  auto* t = v->mutable_type()->mutable_tensor_type();
  t->set_elem_type(onnx::TensorProto::FLOAT);
  auto* shape = t->mutable_shape();
  for (int64_t d : dims) {
    if (d < 0) {
      shape->add_dim()->set_dim_param(onnx_format::kBatchDim);
    } else {
      shape->add_dim()->set_dim_value(d);
    }
  }
}

void AddFloats(onnx::GraphProto* g, const std::string& name,
               const std::vector<int64_t>& dims,
               const std::vector<float>& values) {
  onnx::TensorProto* t = g->add_initializer();
  t->set_name(name);
  t->set_data_type(onnx::TensorProto::FLOAT);
  for (int64_t d : dims) t->add_dims(d);
  // raw_data is little-endian, as this machine's floats.
  std::string raw(values.size() * sizeof(float), '\0');
  std::memcpy(raw.data(), values.data(), raw.size());
  t->set_raw_data(std::move(raw));
}

onnx::NodeProto* AddNode(onnx::GraphProto* g, const std::string& name,
                         const std::string& op,
                         const std::vector<std::string>& inputs,
                         const std::string& output) {
  onnx::NodeProto* n = g->add_node();
  n->set_name(name);
  n->set_op_type(op);
  for (const std::string& in : inputs) n->add_input(in);
  n->add_output(output);
  return n;
}

void SetInts(onnx::NodeProto* n, const std::string& name,
             const std::vector<int64_t>& values) {
  onnx::AttributeProto* a = n->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INTS);
  for (int64_t v : values) a->add_ints(v);
}

void SetInt(onnx::NodeProto* n, const std::string& name, int64_t value) {
  onnx::AttributeProto* a = n->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INT);
  a->set_i(value);
}

void AddMetadata(onnx::ModelProto* m, const std::string& key,
                 const std::string& value) {
  onnx::StringStringEntryProto* e = m->add_metadata_props();
  e->set_key(key);
  e->set_value(value);
}

}  // namespace

absl::StatusOr<std::string> ModelToOnnx(const Model& model) {
  auto layout = LayoutFromProto(model.layout());
  if (!layout.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("model layout: ", layout.status().message()));
  }
  // NetworkFromModel checks the network and the parameter count.
  auto net = NetworkFromModel(model, *layout);
  if (!net.ok()) return net.status();
  const nn::NetworkConfig& c = net->config();
  const float* p = model.params().data();

  onnx::ModelProto m;
  m.set_ir_version(onnx_format::kExportIrVersion);
  m.set_producer_name("scoe");
  m.set_model_version(model.version());
  m.set_doc_string(
      "SCoE DQN: Q-values of the 6 actions (N E S W P D) of an observation "
      "[N, 5, rows, cols]; the greedy action is the argmax.");
  onnx::OperatorSetIdProto* opset = m.add_opset_import();
  opset->set_domain("");
  opset->set_version(onnx_format::kExportOpset);
  AddMetadata(&m, onnx_format::kLayoutKey, ToTextProto(model.layout()));
  AddMetadata(&m, onnx_format::kVersionKey, absl::StrCat(model.version()));
  AddMetadata(&m, onnx_format::kEpisodesKey, absl::StrCat(model.episodes()));

  onnx::GraphProto* g = m.mutable_graph();
  g->set_name("scoe_dqn");
  SetShape(g->add_input(), {-1, c.in_channels, c.height, c.width});
  g->mutable_input(0)->set_name(onnx_format::kInputName);

  std::string x = onnx_format::kInputName;
  int channels = c.in_channels, h = c.height, w = c.width;
  const int k = c.kernel;
  const auto& blocks = net->param_layout();
  size_t block = 0;
  for (int i = 0; i < c.conv_layers; ++i) {
    const int f = c.filters;
    // [kh][kw][in][out] -> [out][in][kh][kw].
    const float* kernel = p + blocks[block++].offset;
    std::vector<float> weight(static_cast<size_t>(f) * channels * k * k);
    for (int ky = 0; ky < k; ++ky)
      for (int kx = 0; kx < k; ++kx)
        for (int ci = 0; ci < channels; ++ci)
          for (int fo = 0; fo < f; ++fo) {
            weight[((static_cast<size_t>(fo) * channels + ci) * k + ky) * k +
                   kx] = kernel[((ky * k + kx) * channels + ci) * f + fo];
          }
    const float* bias = p + blocks[block++].offset;
    const std::string name = absl::StrCat("conv", i);
    AddFloats(g, name + ".weight", {f, channels, k, k}, weight);
    AddFloats(g, name + ".bias", {f}, std::vector<float>(bias, bias + f));
    onnx::NodeProto* conv = AddNode(
        g, name, "Conv", {x, name + ".weight", name + ".bias"}, name + ".out");
    SetInts(conv, "kernel_shape", {k, k});
    SetInts(conv, "strides", {1, 1});
    if (c.padding == nn::Padding::kSame) {
      // TensorFlow's 'same': the odd pixel (even kernels) at the end.
      const int lo = (k - 1) / 2, hi = k / 2;
      SetInts(conv, "pads", {lo, lo, hi, hi});
    } else {
      SetInts(conv, "pads", {0, 0, 0, 0});
      h -= k - 1;
      w -= k - 1;
    }
    AddNode(g, absl::StrCat("relu", i), "Relu", {name + ".out"},
            absl::StrCat("relu", i, ".out"));
    x = absl::StrCat("relu", i, ".out");
    channels = f;
  }
  onnx::NodeProto* flatten = AddNode(g, "flatten", "Flatten", {x}, "flat");
  SetInt(flatten, "axis", 1);

  // The dense kernel's inputs are (y, x, channel); ONNX's flatten of NCHW
  // gives (channel, y, x). Gemm with transB = 1 takes [units][in].
  const int in = channels * h * w, units = c.dense_units;
  const float* dense = p + blocks[block++].offset;
  std::vector<float> dense_w(static_cast<size_t>(units) * in);
  for (int y = 0; y < h; ++y)
    for (int xx = 0; xx < w; ++xx)
      for (int ci = 0; ci < channels; ++ci) {
        const size_t own = (static_cast<size_t>(y) * w + xx) * channels + ci;
        const size_t theirs = (static_cast<size_t>(ci) * h + y) * w + xx;
        for (int u = 0; u < units; ++u) {
          dense_w[static_cast<size_t>(u) * in + theirs] =
              dense[own * units + u];
        }
      }
  const float* dense_b = p + blocks[block++].offset;
  AddFloats(g, "dense.weight", {units, in}, dense_w);
  AddFloats(g, "dense.bias", {units},
            std::vector<float>(dense_b, dense_b + units));
  SetInt(AddNode(g, "dense", "Gemm", {"flat", "dense.weight", "dense.bias"},
                 "dense.out"),
         "transB", 1);
  AddNode(g, "dense_relu", "Relu", {"dense.out"}, "hidden");

  const int outputs = c.outputs;
  const float* out_k = p + blocks[block++].offset;
  std::vector<float> out_w(static_cast<size_t>(outputs) * units);
  for (int u = 0; u < units; ++u)
    for (int a = 0; a < outputs; ++a) {
      out_w[static_cast<size_t>(a) * units + u] = out_k[u * outputs + a];
    }
  const float* out_b = p + blocks[block++].offset;
  AddFloats(g, "output.weight", {outputs, units}, out_w);
  AddFloats(g, "output.bias", {outputs},
            std::vector<float>(out_b, out_b + outputs));
  SetInt(
      AddNode(g, "output", "Gemm", {"hidden", "output.weight", "output.bias"},
              onnx_format::kOutputName),
      "transB", 1);
  SetShape(g->add_output(), {-1, outputs});
  g->mutable_output(0)->set_name(onnx_format::kOutputName);

  try {
    onnx::checker::check_model(m);
  } catch (const std::exception& e) {
    return absl::InternalError(
        absl::StrCat("the exported graph fails ONNX's checker: ", e.what()));
  }
  std::string bytes;
  if (!m.SerializeToString(&bytes)) {
    return absl::InternalError("cannot serialize the ONNX model");
  }
  return bytes;
}

}  // namespace scoe
