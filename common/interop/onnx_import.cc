// See onnx_import.h. Four passes: every node's op is one the mapping knows
// (so an unknown op is named before libonnx says anything); libonnx's
// checker (a malformed graph); a walk down the chain that checks every node
// against the project's network; libonnx's strict shape inference (a graph
// whose declared shapes disagree). Then the weights are converted from
// ONNX's layouts to the network's (nn/network.h) into a scoe.Model.
#include "common/interop/onnx_import.h"

#include <algorithm>
#include <cstring>
#include <exception>
#include <filesystem>
#include <limits>
#include <optional>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/base/text_proto.h"
#include "common/domain/smart_factory.h"
#include "common/interop/onnx_format.h"
#include "common/learner/dqn.h"
#include "google/protobuf/util/message_differencer.h"
#include "onnx/checker.h"
#include "onnx/onnx_pb.h"
#include "onnx/shape_inference/implementation.h"

namespace scoe {
namespace {

// Limits of the project's network (dqn.proto's NetworkSpec).
constexpr int kMaxConvLayers = 6;
constexpr int kMaxFilters = 512;
constexpr int kMaxKernel = 7;
constexpr int kMaxDenseUnits = 4096;
// The newest IR version read (see ModelFromOnnx).
constexpr int64_t kNewestIrVersion = 10;

absl::Status Refuse(absl::string_view what) {
  return absl::InvalidArgumentError(what);
}

// "node 'conv1' (Conv)", or "node #3 (Conv)" for an unnamed node.
std::string NodeName(const onnx::NodeProto& n, int index) {
  return n.name().empty()
             ? absl::StrCat("node #", index, " (", n.op_type(), ")")
             : absl::StrCat("node '", n.name(), "' (", n.op_type(), ")");
}

// A constant: an initializer or a Constant node's value.
struct Tensor {
  std::vector<int64_t> dims;
  std::vector<float> floats;  // FLOAT tensors
  std::vector<int64_t> ints;  // INT64 tensors
  bool is_float = false;
  int64_t size() const {
    return is_float ? static_cast<int64_t>(floats.size())
                    : static_cast<int64_t>(ints.size());
  }
};

std::string Dims(const std::vector<int64_t>& dims) {
  return absl::StrCat("[", absl::StrJoin(dims, ", "), "]");
}

// The `count` values of `t`, from raw_data (little-endian, as this
// machine) or from its typed field `typed`.
template <typename T, typename Repeated>
absl::Status CopyValues(const onnx::TensorProto& t, const Repeated& typed,
                        absl::string_view what,
                        const std::vector<int64_t>& dims, int64_t count,
                        std::vector<T>* out) {
  const bool raw = t.has_raw_data();
  const int64_t given =
      raw ? static_cast<int64_t>(t.raw_data().size() / sizeof(T))
          : typed.size();
  if (given != count || (raw && t.raw_data().size() % sizeof(T) != 0)) {
    return Refuse(absl::StrCat(what, ": ", given, " values, its dims ",
                               Dims(dims), " need ", count));
  }
  out->resize(count);
  if (raw) {
    std::memcpy(out->data(), t.raw_data().data(), count * sizeof(T));
  } else {
    std::copy(typed.begin(), typed.end(), out->begin());
  }
  return absl::OkStatus();
}

absl::StatusOr<Tensor> ReadTensor(const onnx::TensorProto& t,
                                  absl::string_view what) {
  if (t.data_location() == onnx::TensorProto::EXTERNAL ||
      t.external_data_size() > 0) {
    return Refuse(absl::StrCat(
        what,
        ": its data is in an external file; allowed: data inside the "
        "model (save without external data)"));
  }
  if (t.has_segment()) {
    return Refuse(absl::StrCat(what, ": segmented tensors are not allowed"));
  }
  Tensor out;
  int64_t count = 1;
  for (int64_t d : t.dims()) {
    if (d < 0 || d > onnx_format::kMaxFileBytes) {
      return Refuse(absl::StrCat(what, ": dimension ", d, " out of range"));
    }
    count *= std::max<int64_t>(d, 1);
    if (count > onnx_format::kMaxFileBytes) {
      return Refuse(absl::StrCat(what, ": too many elements"));
    }
    out.dims.push_back(d);
  }
  for (int64_t d : out.dims) {
    if (d == 0) count = 0;
  }
  if (t.data_type() == onnx::TensorProto::FLOAT) {
    out.is_float = true;
    if (auto s =
            CopyValues(t, t.float_data(), what, out.dims, count, &out.floats);
        !s.ok()) {
      return s;
    }
  } else if (t.data_type() == onnx::TensorProto::INT64) {
    if (auto s =
            CopyValues(t, t.int64_data(), what, out.dims, count, &out.ints);
        !s.ok()) {
      return s;
    }
  } else {
    return Refuse(
        absl::StrCat(what, ": data type ", t.data_type(),
                     "; allowed: FLOAT (1) weights and INT64 (7) shapes"));
  }
  return out;
}

const onnx::AttributeProto* Attr(const onnx::NodeProto& n,
                                 absl::string_view name) {
  for (const onnx::AttributeProto& a : n.attribute()) {
    if (a.name() == name) return &a;
  }
  return nullptr;
}

int64_t IntAttr(const onnx::NodeProto& n, absl::string_view name,
                int64_t fallback) {
  const onnx::AttributeProto* a = Attr(n, name);
  return a == nullptr ? fallback : a->i();
}

std::optional<std::vector<int64_t>> IntsAttr(const onnx::NodeProto& n,
                                             absl::string_view name) {
  const onnx::AttributeProto* a = Attr(n, name);
  if (a == nullptr) return std::nullopt;
  return std::vector<int64_t>(a->ints().begin(), a->ints().end());
}

// The ops torch writes for a shape computed from the input (x.view(
// x.size(0), -1) with a dynamic batch) get a hint.
std::string ShapeHint(const std::string& op) {
  static const char* const kShapeOps[] = {"Shape",  "Gather",  "Unsqueeze",
                                          "Concat", "Squeeze", "Slice"};
  if (std::find(std::begin(kShapeOps), std::end(kShapeOps), op) ==
      std::end(kShapeOps)) {
    return "";
  }
  return "; a shape computed in the graph? flatten with a constant shape: "
         "torch.flatten(x, 1) or nn.Flatten()";
}

// Pass 1: only ops the mapping knows, in the default domain.
absl::Status CheckOps(const onnx::GraphProto& g) {
  static const char* const kOps[] = {
      "Conv",   "Relu", "Flatten",  "Reshape",  "Gemm",
      "MatMul", "Add",  "Constant", "Identity", "Transpose"};
  for (int i = 0; i < g.node_size(); ++i) {
    const onnx::NodeProto& n = g.node(i);
    const bool known = std::find(std::begin(kOps), std::end(kOps),
                                 n.op_type()) != std::end(kOps);
    if (!known || (!n.domain().empty() && n.domain() != "ai.onnx")) {
      return Refuse(absl::StrCat(
          NodeName(n, i),
          n.domain().empty() ? ""
                             : absl::StrCat(" of domain '", n.domain(), "'"),
          ": op not allowed; allowed (default domain): ", kOnnxAllowedOps,
          " (docs/onnx.md)", ShapeHint(n.op_type())));
    }
  }
  return absl::OkStatus();
}

struct Dense {
  int inputs = 0, units = 0;
  std::vector<float> kernel;  // [in][units], in the ONNX flatten order
  std::vector<float> bias;    // [units]
  bool has_bias = false;
};

// What the chain has built so far.
struct Chain {
  // The data tensor: an image [N, channels, h, w] until flattened, then
  // [N, features].
  std::string tensor;
  bool flat = false;
  int channels = 0, h = 0, w = 0;
  int features = 0;
  // A layer waiting for its Relu (a conv layer or the hidden dense layer).
  bool needs_relu = false;
  int conv_layers = 0, filters = 0, kernel = 0;
  std::optional<nn::Padding> padding;
  std::vector<std::vector<float>> conv_kernels;  // [out][in][kh][kw] each
  std::vector<std::vector<float>> conv_biases;
  int image_channels = 0, image_h = 0, image_w = 0;  // at the flatten
  std::vector<Dense> dense;
};

class Mapper {
 public:
  // Whether the input's batch dimension is a fixed 1 (Reshape may then
  // name it).
  void set_batch_one(bool batch_one) { batch_one_ = batch_one; }

  absl::Status AddConstant(const std::string& name, const onnx::TensorProto& t,
                           absl::string_view what) {
    auto tensor = ReadTensor(t, what);
    if (!tensor.ok()) return tensor.status();
    constants_[name] = std::move(*tensor);
    return absl::OkStatus();
  }
  const Tensor* Constant(const std::string& name) const {
    auto it = constants_.find(name);
    return it == constants_.end() ? nullptr : &it->second;
  }

  absl::Status Node(const onnx::NodeProto& n, int index, Chain& c);

 private:
  absl::Status Conv(const onnx::NodeProto& n, const std::string& node,
                    Chain& c);
  absl::Status Flatten(const onnx::NodeProto& n, const std::string& node,
                       Chain& c);
  absl::Status Reshape(const onnx::NodeProto& n, const std::string& node,
                       Chain& c);
  absl::Status Gemm(const onnx::NodeProto& n, const std::string& node,
                    Chain& c);
  absl::Status MatMul(const onnx::NodeProto& n, const std::string& node,
                      Chain& c);
  absl::Status AddBias(const onnx::NodeProto& n, const std::string& node,
                       Chain& c);
  absl::Status StartDense(const std::string& node, Chain& c, int inputs,
                          int units);
  // The bias of a dense layer from a tensor [units], [1, units] or a scalar.
  absl::Status Bias(const std::string& node, const Tensor& t, int units,
                    std::vector<float>* out);

  bool batch_one_ = false;
  absl::flat_hash_map<std::string, Tensor> constants_;
};

absl::Status Mapper::Node(const onnx::NodeProto& n, int index, Chain& c) {
  const std::string node = NodeName(n, index);
  if (n.output_size() != 1) {
    return Refuse(
        absl::StrCat(node, ": ", n.output_size(), " outputs; allowed: one"));
  }
  const std::string& op = n.op_type();
  if (op == "Constant") {
    const onnx::AttributeProto* value = Attr(n, "value");
    if (value == nullptr || n.attribute_size() != 1) {
      return Refuse(absl::StrCat(
          node, ": allowed only with the attribute 'value' (a tensor)"));
    }
    return AddConstant(n.output(0), value->t(), node);
  }
  // Ops on constants are folded here.
  if ((op == "Identity" || op == "Transpose") && n.input_size() == 1 &&
      Constant(n.input(0)) != nullptr) {
    Tensor t = *Constant(n.input(0));
    if (op == "Transpose") {
      const auto perm = IntsAttr(n, "perm");
      if (t.dims.size() != 2 || !t.is_float ||
          (perm.has_value() && *perm != std::vector<int64_t>{1, 0})) {
        return Refuse(absl::StrCat(
            node,
            ": allowed only on a constant 2-D float tensor with perm "
            "[1, 0] (a weight matrix), got dims ",
            Dims(t.dims)));
      }
      const int64_t rows = t.dims[0], cols = t.dims[1];
      std::vector<float> out(t.floats.size());
      for (int64_t i = 0; i < rows; ++i)
        for (int64_t j = 0; j < cols; ++j)
          out[j * rows + i] = t.floats[i * cols + j];
      t.floats = std::move(out);
      t.dims = {cols, rows};
    }
    constants_[n.output(0)] = std::move(t);
    return absl::OkStatus();
  }
  // Every other node is a step of the chain: it reads the chain's tensor
  // (and constants) and its output becomes the chain's tensor.
  int data_inputs = 0;
  for (const std::string& in : n.input()) {
    if (in.empty() || Constant(in) != nullptr) continue;
    if (in != c.tensor) {
      return Refuse(absl::StrCat(
          node, ": reads '", in,
          "', which is neither a constant nor the output of the layer "
          "before; allowed: a single chain from the input to the output"));
    }
    ++data_inputs;
  }
  if (data_inputs != 1) {
    return Refuse(
        absl::StrCat(node,
                     data_inputs == 0 ? ": reads only constants"
                                      : ": reads the layer before twice",
                     "; allowed: a single chain from the input to the output"));
  }
  // A MatMul's Add (its bias) comes between the layer and its Relu.
  const bool bias_pending =
      op == "Add" && !c.dense.empty() && !c.dense.back().has_bias;
  if (op != "Relu" && op != "Identity" && !bias_pending && c.needs_relu) {
    return Refuse(absl::StrCat(
        node, ": follows a ", c.flat ? "dense" : "Conv",
        " layer without its Relu; allowed: Relu after every Conv and after "
        "the hidden dense layer"));
  }
  absl::Status s;
  if (op == "Identity") {
    // Nothing to do.
  } else if (op == "Relu") {
    if (!c.needs_relu) {
      return Refuse(absl::StrCat(
          node,
          ": Relu allowed only right after a Conv or the hidden dense layer "
          "(the output layer is linear)"));
    }
    c.needs_relu = false;
  } else if (op == "Conv") {
    s = Conv(n, node, c);
  } else if (op == "Flatten") {
    s = Flatten(n, node, c);
  } else if (op == "Reshape") {
    s = Reshape(n, node, c);
  } else if (op == "Gemm") {
    s = Gemm(n, node, c);
  } else if (op == "MatMul") {
    s = MatMul(n, node, c);
  } else if (op == "Add") {
    s = AddBias(n, node, c);
  } else {  // Transpose of a data tensor
    s = Refuse(
        absl::StrCat(node,
                     ": allowed only on a constant (weight) tensor, not on the "
                     "data path; allowed: ",
                     kOnnxAllowedOps));
  }
  if (!s.ok()) return s;
  c.tensor = n.output(0);
  return absl::OkStatus();
}

absl::Status Mapper::Conv(const onnx::NodeProto& n, const std::string& node,
                          Chain& c) {
  if (c.flat) {
    return Refuse(absl::StrCat(
        node, ": after the flatten; allowed: Conv layers before it"));
  }
  if (c.conv_layers == kMaxConvLayers) {
    return Refuse(absl::StrCat(node, ": conv layer ", c.conv_layers + 1,
                               "; allowed: 1 to ", kMaxConvLayers));
  }
  if (n.input_size() < 2 || n.input(0) != c.tensor ||
      Constant(n.input(1)) == nullptr) {
    return Refuse(
        absl::StrCat(node, ": its weight must be a constant (an initializer)"));
  }
  const Tensor& wt = *Constant(n.input(1));
  if (!wt.is_float || wt.dims.size() != 4) {
    return Refuse(absl::StrCat(node, ": weight dims ", Dims(wt.dims),
                               "; allowed: a float [out, in, k, k]"));
  }
  const int64_t f = wt.dims[0], k = wt.dims[2];
  if (wt.dims[1] != c.channels || wt.dims[3] != k) {
    return Refuse(absl::StrCat(
        node, ": weight dims ", Dims(wt.dims), "; allowed: [out, ", c.channels,
        ", k, k] (square kernel on the ", c.channels, " channels before)"));
  }
  if (k < 1 || k > kMaxKernel || k % 2 == 0) {
    return Refuse(absl::StrCat(node, ": kernel ", k, "x", k,
                               "; allowed: odd square kernels 1 to ",
                               kMaxKernel));
  }
  if (f < 1 || f > kMaxFilters) {
    return Refuse(
        absl::StrCat(node, ": ", f, " filters; allowed: 1 to ", kMaxFilters));
  }
  if (c.conv_layers > 0 && (f != c.filters || k != c.kernel)) {
    return Refuse(absl::StrCat(
        node, ": ", f, " filters of ", k, "x", k, " after layers of ",
        c.filters, " filters of ", c.kernel, "x", c.kernel,
        "; allowed: the same filters and kernel in every Conv layer"));
  }
  for (const char* name : {"strides", "dilations"}) {
    const auto v = IntsAttr(n, name);
    if (v.has_value() && *v != std::vector<int64_t>{1, 1}) {
      return Refuse(
          absl::StrCat(node, ": ", name, " ", Dims(*v), "; allowed: [1, 1]"));
    }
  }
  if (IntAttr(n, "group", 1) != 1) {
    return Refuse(
        absl::StrCat(node, ": group ", IntAttr(n, "group", 1), "; allowed: 1"));
  }
  if (const auto ks = IntsAttr(n, "kernel_shape");
      ks.has_value() && *ks != std::vector<int64_t>{k, k}) {
    return Refuse(absl::StrCat(node, ": kernel_shape ", Dims(*ks),
                               " differs from its weight's ", k, "x", k));
  }
  const onnx::AttributeProto* auto_pad = Attr(n, "auto_pad");
  const std::string mode = auto_pad == nullptr ? "NOTSET" : auto_pad->s();
  const std::vector<int64_t> pads =
      IntsAttr(n, "pads").value_or(std::vector<int64_t>{0, 0, 0, 0});
  const int64_t half = (k - 1) / 2;
  nn::Padding padding;
  if ((mode == "NOTSET" || mode == "VALID") &&
      pads == std::vector<int64_t>{0, 0, 0, 0}) {
    padding = nn::Padding::kValid;
  } else if (mode == "SAME_UPPER" || mode == "SAME_LOWER" ||
             (mode == "NOTSET" &&
              pads == std::vector<int64_t>{half, half, half, half})) {
    padding = nn::Padding::kSame;  // k is odd: both SAME modes agree
  } else {
    return Refuse(
        absl::StrCat(node, ": auto_pad ", mode, " with pads ", Dims(pads),
                     "; allowed: no padding (valid) or ", half,
                     " on every side (same), the same in every Conv layer"));
  }
  if (k == 1) padding = c.padding.value_or(padding);  // either is the same
  if (c.padding.has_value() && *c.padding != padding) {
    return Refuse(absl::StrCat(
        node, ": ", padding == nn::Padding::kSame ? "same" : "valid",
        " padding after ", *c.padding == nn::Padding::kSame ? "same" : "valid",
        "; allowed: the same padding in every Conv layer"));
  }
  if (padding == nn::Padding::kValid && (c.h < k || c.w < k)) {
    return Refuse(absl::StrCat(node, ": a ", k, "x", k, " kernel on a ", c.h,
                               "x", c.w, " map without padding"));
  }
  std::vector<float> bias(f, 0.0f);
  if (n.input_size() >= 3 && !n.input(2).empty()) {
    const Tensor* b = Constant(n.input(2));
    if (b == nullptr || !b->is_float || b->dims != std::vector<int64_t>{f}) {
      return Refuse(absl::StrCat(node, ": its bias must be a constant float [",
                                 f, "]", b == nullptr ? "" : ", got dims ",
                                 b == nullptr ? "" : Dims(b->dims)));
    }
    bias = b->floats;
  }
  c.padding = padding;
  c.filters = static_cast<int>(f);
  c.kernel = static_cast<int>(k);
  c.conv_kernels.push_back(wt.floats);
  c.conv_biases.push_back(std::move(bias));
  ++c.conv_layers;
  c.channels = static_cast<int>(f);
  if (padding == nn::Padding::kValid) {
    c.h -= static_cast<int>(k) - 1;
    c.w -= static_cast<int>(k) - 1;
  }
  c.needs_relu = true;
  return absl::OkStatus();
}

absl::Status Mapper::Flatten(const onnx::NodeProto& n, const std::string& node,
                             Chain& c) {
  const int64_t axis = IntAttr(n, "axis", 1);
  if (c.flat) {
    if (axis == 1 || axis == -1) return absl::OkStatus();  // [N, F] stays
    return Refuse(absl::StrCat(node, ": axis ", axis, "; allowed: 1"));
  }
  if (axis != 1 && axis != -3) {
    return Refuse(absl::StrCat(node, ": axis ", axis,
                               "; allowed: 1 (keep the batch dimension)"));
  }
  c.flat = true;
  c.features = c.channels * c.h * c.w;
  c.image_channels = c.channels;
  c.image_h = c.h;
  c.image_w = c.w;
  return absl::OkStatus();
}

absl::Status Mapper::Reshape(const onnx::NodeProto& n, const std::string& node,
                             Chain& c) {
  const Tensor* shape = n.input_size() == 2 ? Constant(n.input(1)) : nullptr;
  const int features = c.flat ? c.features : c.channels * c.h * c.w;
  const std::string allowed =
      absl::StrCat("; allowed: a constant shape [0 or -1",
                   batch_one_ ? " or 1" : "", ", ", features,
                   " or -1] (flatten keeping the batch; with torch: "
                   "torch.flatten(x, 1) or nn.Flatten())");
  if (shape == nullptr || shape->is_float || shape->ints.size() != 2) {
    return Refuse(absl::StrCat(node, ": shape ",
                               shape == nullptr
                                   ? "computed in the graph"
                                   : absl::StrCat(Dims(shape->ints)),
                               allowed));
  }
  if (IntAttr(n, "allowzero", 0) != 0) {
    return Refuse(absl::StrCat(node, ": allowzero 1; allowed: 0"));
  }
  const int64_t a = shape->ints[0], b = shape->ints[1];
  const bool batch_ok = a == 0 || a == -1 || (a == 1 && batch_one_);
  const bool features_ok = b == features || (b == -1 && a != -1);
  if (!batch_ok || !features_ok) {
    return Refuse(absl::StrCat(node, ": shape ", Dims(shape->ints), allowed));
  }
  if (!c.flat) {
    c.flat = true;
    c.features = features;
    c.image_channels = c.channels;
    c.image_h = c.h;
    c.image_w = c.w;
  }
  return absl::OkStatus();
}

absl::Status Mapper::StartDense(const std::string& node, Chain& c, int inputs,
                                int units) {
  if (!c.flat) {
    return Refuse(absl::StrCat(
        node,
        ": on an image; allowed: a Flatten (or Reshape) before the "
        "dense layers"));
  }
  if (c.dense.size() == 2) {
    return Refuse(absl::StrCat(
        node,
        ": a third dense layer; allowed: one hidden dense layer (with "
        "Relu) and the output layer"));
  }
  if (inputs != c.features) {
    return Refuse(absl::StrCat(node, ": weight for ", inputs, " inputs on ",
                               c.features, " features"));
  }
  const bool hidden = c.dense.empty();
  if (hidden && (units < 1 || units > kMaxDenseUnits)) {
    return Refuse(absl::StrCat(
        node, ": ", units, " hidden units; allowed: 1 to ", kMaxDenseUnits));
  }
  if (!hidden && units != kNumActions) {
    return Refuse(absl::StrCat(node, ": ", units,
                               " outputs; allowed: ", kNumActions,
                               " (one Q-value or logit per action N E S W "
                               "P D)"));
  }
  Dense d;
  d.inputs = inputs;
  d.units = units;
  d.bias.assign(units, 0.0f);
  c.dense.push_back(std::move(d));
  c.features = units;
  c.needs_relu = hidden;
  return absl::OkStatus();
}

absl::Status Mapper::Bias(const std::string& node, const Tensor& t, int units,
                          std::vector<float>* out) {
  const bool vector = t.dims == std::vector<int64_t>{units} ||
                      t.dims == std::vector<int64_t>{1, units};
  const bool scalar = t.size() == 1 && t.dims.size() <= 2;
  if (!t.is_float || (!vector && !scalar)) {
    return Refuse(absl::StrCat(node, ": bias dims ", Dims(t.dims),
                               "; allowed: a float [", units, "], [1, ", units,
                               "] or a scalar"));
  }
  out->assign(units, 0.0f);
  for (int u = 0; u < units; ++u) (*out)[u] = t.floats[vector ? u : 0];
  return absl::OkStatus();
}

absl::Status Mapper::Gemm(const onnx::NodeProto& n, const std::string& node,
                          Chain& c) {
  if (n.input(0) != c.tensor || n.input_size() < 2 ||
      Constant(n.input(1)) == nullptr) {
    return Refuse(absl::StrCat(
        node,
        ": allowed as input x constant weight (A is the layer before, "
        "B an initializer)"));
  }
  const onnx::AttributeProto* alpha = Attr(n, "alpha");
  const onnx::AttributeProto* beta = Attr(n, "beta");
  if (IntAttr(n, "transA", 0) != 0 || (alpha != nullptr && alpha->f() != 1) ||
      (beta != nullptr && beta->f() != 1)) {
    return Refuse(absl::StrCat(node, ": transA ", IntAttr(n, "transA", 0),
                               ", alpha ", alpha == nullptr ? 1.0f : alpha->f(),
                               ", beta ", beta == nullptr ? 1.0f : beta->f(),
                               "; allowed: transA 0, alpha 1, beta 1"));
  }
  const bool trans_b = IntAttr(n, "transB", 0) != 0;
  const Tensor& wt = *Constant(n.input(1));
  if (!wt.is_float || wt.dims.size() != 2 || wt.dims[0] < 1 || wt.dims[1] < 1 ||
      wt.dims[0] > std::numeric_limits<int>::max() ||
      wt.dims[1] > std::numeric_limits<int>::max()) {
    return Refuse(absl::StrCat(node, ": weight dims ", Dims(wt.dims),
                               "; allowed: a float matrix"));
  }
  const int inputs = static_cast<int>(trans_b ? wt.dims[1] : wt.dims[0]);
  const int units = static_cast<int>(trans_b ? wt.dims[0] : wt.dims[1]);
  if (auto s = StartDense(node, c, inputs, units); !s.ok()) return s;
  Dense& d = c.dense.back();
  d.kernel.resize(static_cast<size_t>(inputs) * units);
  for (int64_t i = 0; i < inputs; ++i)
    for (int64_t u = 0; u < units; ++u) {
      d.kernel[i * units + u] =
          trans_b ? wt.floats[u * inputs + i] : wt.floats[i * units + u];
    }
  if (n.input_size() >= 3 && !n.input(2).empty()) {
    const Tensor* b = Constant(n.input(2));
    if (b == nullptr) {
      return Refuse(absl::StrCat(node, ": its bias C must be a constant"));
    }
    if (auto s = Bias(node, *b, units, &d.bias); !s.ok()) return s;
    d.has_bias = true;
  }
  return absl::OkStatus();
}

absl::Status Mapper::MatMul(const onnx::NodeProto& n, const std::string& node,
                            Chain& c) {
  if (n.input_size() != 2 || n.input(0) != c.tensor ||
      Constant(n.input(1)) == nullptr) {
    return Refuse(
        absl::StrCat(node, ": allowed as input x constant weight [in, units]"));
  }
  const Tensor& wt = *Constant(n.input(1));
  if (!wt.is_float || wt.dims.size() != 2 || wt.dims[0] < 1 || wt.dims[1] < 1 ||
      wt.dims[0] > std::numeric_limits<int>::max() ||
      wt.dims[1] > std::numeric_limits<int>::max()) {
    return Refuse(absl::StrCat(node, ": weight dims ", Dims(wt.dims),
                               "; allowed: a float matrix [in, units]"));
  }
  const int inputs = static_cast<int>(wt.dims[0]);
  const int units = static_cast<int>(wt.dims[1]);
  if (auto s = StartDense(node, c, inputs, units); !s.ok()) return s;
  c.dense.back().kernel = wt.floats;
  return absl::OkStatus();
}

absl::Status Mapper::AddBias(const onnx::NodeProto& n, const std::string& node,
                             Chain& c) {
  const std::string& other = n.input(0) == c.tensor ? n.input(1) : n.input(0);
  const Tensor* b = Constant(other);
  if (c.dense.empty() || c.dense.back().has_bias || b == nullptr || !c.flat) {
    return Refuse(absl::StrCat(
        node,
        ": allowed only as the constant bias right after a MatMul (or "
        "a Gemm without C)"));
  }
  Dense& d = c.dense.back();
  if (auto s = Bias(node, *b, d.units, &d.bias); !s.ok()) return s;
  d.has_bias = true;
  return absl::OkStatus();
}

// The graph's one data input: [N, 5, rows, cols] float, N symbolic or 1.
absl::StatusOr<std::string> CheckInput(const onnx::GraphProto& g,
                                       const Mapper& m,
                                       const FactoryLayout& layout,
                                       bool* batch_one) {
  const std::string want =
      absl::StrCat("float [N, ", kObservationPlanes, ", ", layout.rows, ", ",
                   layout.cols, "] (N symbolic or 1; the layout's ",
                   layout.rows, "x", layout.cols, " grid)");
  const onnx::ValueInfoProto* input = nullptr;
  for (const onnx::ValueInfoProto& v : g.input()) {
    if (m.Constant(v.name()) != nullptr) continue;  // an initializer
    if (input != nullptr) {
      return Refuse(absl::StrCat("graph inputs '", input->name(), "' and '",
                                 v.name(), "'; allowed: one input, ", want));
    }
    input = &v;
  }
  if (input == nullptr) {
    return Refuse(absl::StrCat("the graph has no input; allowed: one, ", want));
  }
  const std::string name = absl::StrCat("graph input '", input->name(), "'");
  if (!input->type().has_tensor_type() ||
      input->type().tensor_type().elem_type() != onnx::TensorProto::FLOAT ||
      !input->type().tensor_type().has_shape()) {
    return Refuse(absl::StrCat(
        name, ": not a float tensor with a shape; allowed: ", want));
  }
  const auto& shape = input->type().tensor_type().shape();
  const int64_t expect[] = {-1, kObservationPlanes, layout.rows, layout.cols};
  bool ok = shape.dim_size() == 4;
  *batch_one = false;
  for (int i = 0; ok && i < 4; ++i) {
    const auto& d = shape.dim(i);
    if (i == 0) {
      if (d.has_dim_value()) {
        ok = d.dim_value() == 1;
        *batch_one = true;
      }
    } else {
      ok = d.has_dim_value() && d.dim_value() == expect[i];
    }
  }
  if (!ok) {
    std::vector<std::string> dims;
    for (const auto& d : shape.dim()) {
      dims.push_back(d.has_dim_value()   ? absl::StrCat(d.dim_value())
                     : d.has_dim_param() ? d.dim_param()
                                         : "?");
    }
    return Refuse(absl::StrCat(name, ": shape [", absl::StrJoin(dims, ", "),
                               "]; allowed: ", want));
  }
  return input->name();
}

absl::StatusOr<FactoryLayout> ChooseLayout(const onnx::ModelProto& m,
                                           const FactoryLayout* given) {
  const onnx::StringStringEntryProto* stored = nullptr;
  for (const auto& e : m.metadata_props()) {
    if (e.key() == onnx_format::kLayoutKey) stored = &e;
  }
  if (stored == nullptr) {
    return given != nullptr ? *given : DefaultLayout();
  }
  const std::string what =
      absl::StrCat("metadata_props '", onnx_format::kLayoutKey, "'");
  Layout proto;
  if (auto s = ParseTextProto(stored->value(), what, &proto); !s.ok()) {
    return Refuse(s.message());
  }
  auto layout = LayoutFromProto(proto);
  if (!layout.ok()) {
    return Refuse(absl::StrCat(what, ": ", layout.status().message()));
  }
  if (given != nullptr &&
      !google::protobuf::util::MessageDifferencer::Equivalent(given->source,
                                                              layout->source)) {
    return Refuse(absl::StrCat(
        "the layout given is not the one stored in the file's ", what,
        " (the layout the model was exported with); leave it out to use the "
        "stored one"));
  }
  return layout;
}

absl::StatusOr<int64_t> IntMetadata(const onnx::ModelProto& m,
                                    const char* key) {
  for (const auto& e : m.metadata_props()) {
    if (e.key() != key) continue;
    int64_t v;
    if (!absl::SimpleAtoi(e.value(), &v) || v < 0) {
      return Refuse(absl::StrCat("metadata_props '", key, "': '", e.value(),
                                 "' is not a count"));
    }
    return v;
  }
  return 0;
}

}  // namespace

absl::StatusOr<Model> ModelFromOnnx(absl::string_view bytes,
                                    const FactoryLayout* given_layout) {
  if (static_cast<int64_t>(bytes.size()) > onnx_format::kMaxFileBytes) {
    return Refuse(absl::StrCat("the file has ", bytes.size(),
                               " bytes; at most ", onnx_format::kMaxFileBytes,
                               " are read"));
  }
  onnx::ModelProto m;
  if (!m.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) {
    return Refuse(
        "not an ONNX model (the bytes do not parse as onnx.ModelProto: a "
        "truncated or corrupt file?)");
  }
  if (!m.has_graph()) return Refuse("not an ONNX model (it has no graph)");
  const onnx::GraphProto& g = m.graph();
  int64_t opset = -1;
  for (const auto& o : m.opset_import()) {
    if (o.domain().empty() || o.domain() == "ai.onnx") opset = o.version();
  }
  if (opset < onnx_format::kMinOpset || opset > onnx_format::kMaxOpset) {
    return Refuse(absl::StrCat(
        opset < 0 ? std::string("no opset of the default domain")
                  : absl::StrCat("opset ", opset),
        "; allowed: ", onnx_format::kMinOpset, " to ", onnx_format::kMaxOpset,
        " (with torch.onnx.export: opset_version=", onnx_format::kMaxOpset,
        " or lower)"));
  }
  if (auto s = CheckOps(g); !s.ok()) return s;
  if (m.functions_size() > 0) {
    return Refuse("the model defines functions; allowed: none");
  }
  if (m.ir_version() < 3 || m.ir_version() > kNewestIrVersion) {
    return Refuse(absl::StrCat("IR version ", m.ir_version(),
                               "; allowed: 3 to ", kNewestIrVersion));
  }
  // IR versions 9 and 10 (torch >= 2.1 writes them) add tensor types only
  // (float8, 4-bit integers); the mapping takes float and int64 tensors,
  // which IR 8 has, so they are checked as IR 8, libonnx 1.12's newest.
  onnx::ModelProto checked;
  const onnx::ModelProto* to_check = &m;
  if (m.ir_version() > onnx::Version::IR_VERSION) {
    checked = m;
    checked.set_ir_version(onnx::Version::IR_VERSION);
    to_check = &checked;
  }
  try {
    onnx::checker::check_model(*to_check);
  } catch (const std::exception& e) {
    return Refuse(absl::StrCat("ONNX's checker refuses the model: ", e.what()));
  }

  auto layout = ChooseLayout(m, given_layout);
  if (!layout.ok()) return layout.status();

  Mapper mapper;
  for (const onnx::TensorProto& t : g.initializer()) {
    if (auto s = mapper.AddConstant(
            t.name(), t, absl::StrCat("initializer '", t.name(), "'"));
        !s.ok()) {
      return s;
    }
  }
  bool batch_one = false;
  auto input = CheckInput(g, mapper, *layout, &batch_one);
  if (!input.ok()) return input.status();
  mapper.set_batch_one(batch_one);
  Chain c;
  c.tensor = *input;
  c.channels = kObservationPlanes;
  c.h = layout->rows;
  c.w = layout->cols;
  for (int i = 0; i < g.node_size(); ++i) {
    if (auto s = mapper.Node(g.node(i), i, c); !s.ok()) return s;
  }
  if (g.output_size() != 1) {
    return Refuse(absl::StrCat("the graph has ", g.output_size(),
                               " outputs; allowed: one, the Q-values [N, ",
                               kNumActions, "]"));
  }
  if (c.dense.size() != 2 || c.needs_relu || g.output(0).name() != c.tensor) {
    return Refuse(absl::StrCat(
        "graph output '", g.output(0).name(),
        "' is not the output of a complete network; allowed: the chain ",
        "[Conv, Relu] x 0..6, Flatten, dense, Relu, dense (a dense is Gemm, "
        "or MatMul + Add) ending in the graph output (",
        c.dense.size(), " dense layers found",
        c.needs_relu ? ", the last without its Relu" : "", ")"));
  }

  // Shape inference only now: libonnx 1.12's divides by a Conv's strides
  // unchecked (fuzz_onnx found it), and the mapping has by now refused
  // every attribute but the project's own.
  try {
    onnx::ModelProto inferred = *to_check;
    onnx::shape_inference::InferShapes(
        inferred, onnx::OpSchemaRegistry::Instance(),
        onnx::ShapeInferenceOptions(/*check_type_val=*/true,
                                    /*strict_mode_val=*/1,
                                    /*data_prop_val=*/false));
  } catch (const std::exception& e) {
    return Refuse(
        absl::StrCat("ONNX's shape inference refuses the model: ", e.what()));
  }

  // The project's network: conv layers first ((kh, kw, in, out) kernels),
  // then the dense layers with inputs in (y, x, channel) order. An MLP gets
  // an identity 1x1 conv in front, which computes 1 * x + 0 (ReLU of a
  // non-negative observation) exactly.
  Model model;
  model.set_version(0);
  if (auto v = IntMetadata(m, onnx_format::kVersionKey); v.ok()) {
    model.set_version(*v);
  } else {
    return v.status();
  }
  if (auto v = IntMetadata(m, onnx_format::kEpisodesKey); v.ok()) {
    model.set_episodes(*v);
  } else {
    return v.status();
  }
  *model.mutable_layout() = layout->source;
  if (c.conv_layers == 0) {
    std::vector<float> identity(kObservationPlanes * kObservationPlanes, 0.0f);
    for (int i = 0; i < kObservationPlanes; ++i) {
      identity[i * kObservationPlanes + i] = 1.0f;
    }
    c.conv_kernels.push_back(identity);
    c.conv_biases.push_back(std::vector<float>(kObservationPlanes, 0.0f));
    c.conv_layers = 1;
    c.filters = kObservationPlanes;
    c.kernel = 1;
    c.padding = nn::Padding::kValid;
  }
  NetworkSpec* spec = model.mutable_network();
  spec->set_conv_layers(c.conv_layers);
  spec->set_filters(c.filters);
  spec->set_kernel(c.kernel);
  spec->set_padding(*c.padding == nn::Padding::kSame ? "same" : "valid");
  spec->set_dense_units(c.dense[0].units);
  auto* params = model.mutable_params();
  int in = kObservationPlanes;
  const int k = c.kernel, f = c.filters;
  for (int layer = 0; layer < c.conv_layers; ++layer) {
    const std::vector<float>& w = c.conv_kernels[layer];
    for (int ky = 0; ky < k; ++ky)
      for (int kx = 0; kx < k; ++kx)
        for (int ci = 0; ci < in; ++ci)
          for (int fo = 0; fo < f; ++fo) {
            params->Add(
                w[((static_cast<size_t>(fo) * in + ci) * k + ky) * k + kx]);
          }
    for (float b : c.conv_biases[layer]) params->Add(b);
    in = f;
  }
  const int ch = c.image_channels, h = c.image_h, w = c.image_w;
  const Dense& hidden = c.dense[0];
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int ci = 0; ci < ch; ++ci) {
        const size_t theirs = (static_cast<size_t>(ci) * h + y) * w + x;
        for (int u = 0; u < hidden.units; ++u) {
          params->Add(hidden.kernel[theirs * hidden.units + u]);
        }
      }
  for (float b : hidden.bias) params->Add(b);
  for (float v : c.dense[1].kernel) params->Add(v);
  for (float b : c.dense[1].bias) params->Add(b);
  // The final word on sizes: the project's own reader.
  if (auto net = NetworkFromModel(model, *layout); !net.ok()) {
    return Refuse(absl::StrCat("the mapped network: ", net.status().message()));
  }
  return model;
}

absl::StatusOr<Model> ReadOnnxModel(const std::string& path,
                                    const FactoryLayout* layout) {
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > static_cast<uintmax_t>(onnx_format::kMaxFileBytes)) {
    return Refuse(absl::StrCat("onnx '", path, "': ", size, " bytes; at most ",
                               onnx_format::kMaxFileBytes, " are read"));
  }
  auto bytes = ReadFile(path);
  if (!bytes.ok()) return bytes.status();
  auto model = ModelFromOnnx(*bytes, layout);
  if (!model.ok()) {
    return absl::Status(
        model.status().code(),
        absl::StrCat("onnx '", path, "': ", model.status().message()));
  }
  return model;
}

}  // namespace scoe
