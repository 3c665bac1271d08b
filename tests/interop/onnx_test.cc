// ONNX import and export (common/interop/): an exported model passes
// libonnx's checker and imports back parameter for parameter, so certify's
// figures are those of the native model over a whole (small) space; graphs
// written the way torch.onnx.export writes them (Gemm with transB, MatMul +
// Add, Reshape with a constant shape, Constant and Transpose nodes, an MLP
// without conv layers) give the Q-values of a naive reference forward pass
// of the ONNX semantics; every refusal names the node, the op and what is
// allowed; a truncated or corrupt file is an error, not a crash.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/base/rng.h"
#include "common/base/text_proto.h"
#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"
#include "common/eval/certify.h"
#include "common/interop/onnx_export.h"
#include "common/interop/onnx_format.h"
#include "common/interop/onnx_import.h"
#include "common/learner/dqn.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "onnx/checker.h"
#include "onnx/onnx_pb.h"
#include "tests/testing/small_layout.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;

FactoryLayout Small() {
  auto l = ParseLayout(kSmallLayout, "small");
  EXPECT_TRUE(l.ok()) << l.status();
  return *l;
}

Model Trained(const FactoryLayout& l, int episodes) {
  auto c = DqnPreset("fast");
  EXPECT_TRUE(c.ok());
  DqnConfig overrides;
  EXPECT_TRUE(
      ParseTextProto(kSmallFastOverrides, "overrides", &overrides).ok());
  c->MergeFrom(overrides);
  auto learner = DqnLearner::Create(*c, l, 3);
  EXPECT_TRUE(learner.ok()) << learner.status();
  ScenarioSpace space(l);
  Rng rng = Rng::Derive(3, "train-scenarios");
  for (int i = 0; i < episodes; ++i) {
    (*learner)->TrainEpisode(space.Sample(rng));
  }
  (*learner)->set_model_version(7);
  return (*learner)->ExportModel();
}

// A model of `spec` on `l` with random weights and biases.
Model Random(const FactoryLayout& l, const NetworkSpec& spec, uint64_t seed) {
  Model m;
  *m.mutable_network() = spec;
  *m.mutable_layout() = l.source;
  DqnConfig c;
  *c.mutable_network() = spec;
  auto resolved = ResolveDqnConfig(c);
  EXPECT_TRUE(resolved.ok());
  const int64_t n = nn::ParamCount(ToNetworkConfig(resolved->network(), l));
  Rng rng = Rng::Derive(seed, "onnx-test");
  for (int64_t i = 0; i < n; ++i) m.add_params(rng.UniformFloat() - 0.5f);
  return m;
}

std::string MustExport(const Model& m) {
  auto bytes = ModelToOnnx(m);
  EXPECT_TRUE(bytes.ok()) << bytes.status();
  return bytes.ok() ? *bytes : "";
}

TEST(OnnxTest, ExportPassesTheCheckerAndImportsBackExactly) {
  const FactoryLayout& l = DefaultLayout();
  for (const char* padding : {"valid", "same"}) {
    NetworkSpec spec;
    spec.set_conv_layers(3);
    spec.set_filters(8);
    spec.set_kernel(3);
    spec.set_padding(padding);
    spec.set_dense_units(16);
    Model m = Random(l, spec, 1);
    m.set_version(4);
    m.set_episodes(1234);
    const std::string bytes = MustExport(m);
    onnx::ModelProto proto;
    ASSERT_TRUE(proto.ParseFromString(bytes));
    EXPECT_NO_THROW(onnx::checker::check_model(proto));
    EXPECT_EQ(proto.opset_import(0).version(), 13);
    auto back = ModelFromOnnx(bytes);
    ASSERT_TRUE(back.ok()) << back.status();
    ASSERT_EQ(back->params_size(), m.params_size());
    EXPECT_EQ(std::memcmp(back->params().data(), m.params().data(),
                          sizeof(float) * m.params_size()),
              0);
    EXPECT_EQ(back->network().DebugString(), m.network().DebugString());
    EXPECT_EQ(back->layout().SerializeAsString(),
              m.layout().SerializeAsString());
    EXPECT_EQ(back->version(), 4);
    EXPECT_EQ(back->episodes(), 1234);
  }
}

TEST(OnnxTest, RoundTripCertifiesExactlyLikeTheNativeModel) {
  const FactoryLayout l = Small();
  const Model native = Trained(l, 500);
  auto imported = ModelFromOnnx(MustExport(native));
  ASSERT_TRUE(imported.ok()) << imported.status();
  auto layout = LayoutFromProto(imported->layout());
  ASSERT_TRUE(layout.ok());
  auto a = NetworkFromModel(native, l);
  auto b = NetworkFromModel(*imported, *layout);
  ASSERT_TRUE(a.ok() && b.ok());
  const std::vector<uint64_t> masks = ScenarioSpace(l).EnumerateMasks();
  auto optima = SolveAll(l, masks, 1, nullptr);
  ASSERT_TRUE(optima.ok());
  const auto oa = EvaluateAll(l, *a, masks, 2, 7, nullptr);
  const auto ob = EvaluateAll(*layout, *b, masks, 2, 7, nullptr);
  const CertifyReport ra = BuildReport(l, masks, *optima, oa, 48);
  const CertifyReport rb = BuildReport(*layout, masks, *optima, ob, 48);
  EXPECT_EQ(ra.SerializeAsString(), rb.SerializeAsString());
  // The test means something only if the agent neither always wins nor
  // always fails.
  EXPECT_GT(ra.successes(), 0);
  EXPECT_GT(ra.failed(), 0);
}

// ---- Graphs as other producers write them.

struct Graph {
  onnx::ModelProto m;
  onnx::GraphProto* g = m.mutable_graph();

  explicit Graph(const FactoryLayout& l, int64_t opset = 13,
                 bool batch_one = false) {
    m.set_ir_version(7);
    m.add_opset_import()->set_version(opset);
    g->set_name("torch_jit");
    auto* in = g->add_input();
    in->set_name("input");
    auto* t = in->mutable_type()->mutable_tensor_type();
    t->set_elem_type(onnx::TensorProto::FLOAT);
    if (batch_one) {
      t->mutable_shape()->add_dim()->set_dim_value(1);
    } else {
      t->mutable_shape()->add_dim()->set_dim_param("batch_size");
    }
    for (int d : {5, l.rows, l.cols}) {
      t->mutable_shape()->add_dim()->set_dim_value(d);
    }
  }
  void Floats(const std::string& name, std::vector<int64_t> dims,
              const std::vector<float>& v) {
    auto* t = g->add_initializer();
    t->set_name(name);
    t->set_data_type(onnx::TensorProto::FLOAT);
    for (int64_t d : dims) t->add_dims(d);
    for (float f : v) t->add_float_data(f);
  }
  onnx::NodeProto* Node(const std::string& op, std::vector<std::string> in,
                        const std::string& out) {
    auto* n = g->add_node();
    n->set_name("/" + op + "_" + std::to_string(g->node_size()));
    n->set_op_type(op);
    for (const auto& i : in) n->add_input(i);
    n->add_output(out);
    return n;
  }
  void Ints(onnx::NodeProto* n, const std::string& name,
            std::vector<int64_t> v) {
    auto* a = n->add_attribute();
    a->set_name(name);
    a->set_type(onnx::AttributeProto::INTS);
    for (int64_t x : v) a->add_ints(x);
  }
  void Int(onnx::NodeProto* n, const std::string& name, int64_t v) {
    auto* a = n->add_attribute();
    a->set_name(name);
    a->set_type(onnx::AttributeProto::INT);
    a->set_i(v);
  }
  // A Constant node holding an int64 tensor.
  void ConstantInts(const std::string& out, std::vector<int64_t> v) {
    auto* n = Node("Constant", {}, out);
    auto* a = n->add_attribute();
    a->set_name("value");
    a->set_type(onnx::AttributeProto::TENSOR);
    a->mutable_t()->set_data_type(onnx::TensorProto::INT64);
    a->mutable_t()->add_dims(static_cast<int64_t>(v.size()));
    for (int64_t x : v) a->mutable_t()->add_int64_data(x);
  }
  void Output(const std::string& name, int units) {
    auto* o = g->add_output();
    o->set_name(name);
    auto* t = o->mutable_type()->mutable_tensor_type();
    t->set_elem_type(onnx::TensorProto::FLOAT);
    t->mutable_shape()->add_dim()->set_dim_param("batch_size");
    t->mutable_shape()->add_dim()->set_dim_value(units);
  }
  std::string Bytes() const { return m.SerializeAsString(); }
};

std::vector<float> Uniform(Rng& rng, size_t n) {
  std::vector<float> v(n);
  for (float& x : v) x = rng.UniformFloat() - 0.5f;
  return v;
}

// A conv DQN in the ONNX semantics, weights in ONNX's layouts, and its
// naive forward pass (NCHW, double sums).
struct Reference {
  int layers = 2, f = 4, k = 3, units = 10;
  bool same = true;
  std::vector<std::vector<float>> conv_w, conv_b;
  std::vector<float> dense_w, dense_b, out_w, out_b;  // [units][in], [6][units]
  int rows = 0, cols = 0;

  std::vector<double> Forward(const std::vector<float>& obs) const {
    int c = 5, h = rows, w = cols;
    std::vector<double> x(obs.begin(), obs.end());
    const int pad = same ? (k - 1) / 2 : 0;
    for (int i = 0; i < layers; ++i) {
      const int oh = same ? h : h - k + 1, ow = same ? w : w - k + 1;
      std::vector<double> y(static_cast<size_t>(f) * oh * ow);
      for (int o = 0; o < f; ++o)
        for (int oy = 0; oy < oh; ++oy)
          for (int ox = 0; ox < ow; ++ox) {
            double s = conv_b[i][o];
            for (int ci = 0; ci < c; ++ci)
              for (int ky = 0; ky < k; ++ky)
                for (int kx = 0; kx < k; ++kx) {
                  const int iy = oy + ky - pad, ix = ox + kx - pad;
                  if (iy < 0 || iy >= h || ix < 0 || ix >= w) continue;
                  s += conv_w[i][((o * c + ci) * k + ky) * k + kx] *
                       x[(ci * h + iy) * w + ix];
                }
            y[(o * oh + oy) * ow + ox] = std::max(s, 0.0);
          }
      x = std::move(y);
      c = f;
      h = oh;
      w = ow;
    }
    const int in = static_cast<int>(x.size());
    std::vector<double> hidden(units);
    for (int u = 0; u < units; ++u) {
      double s = dense_b[u];
      for (int j = 0; j < in; ++j) s += dense_w[u * in + j] * x[j];
      hidden[u] = std::max(s, 0.0);
    }
    std::vector<double> q(kNumActions);
    for (int a = 0; a < kNumActions; ++a) {
      double s = out_b[a];
      for (int u = 0; u < units; ++u) s += out_w[a * units + u] * hidden[u];
      q[a] = s;
    }
    return q;
  }
};

Reference MakeReference(const FactoryLayout& l, int layers, bool same,
                        uint64_t seed) {
  Reference r;
  r.layers = layers;
  r.same = same;
  r.rows = l.rows;
  r.cols = l.cols;
  Rng rng = Rng::Derive(seed, "reference");
  int c = 5, h = l.rows, w = l.cols;
  for (int i = 0; i < layers; ++i) {
    r.conv_w.push_back(Uniform(rng, r.f * c * r.k * r.k));
    r.conv_b.push_back(Uniform(rng, r.f));
    c = r.f;
    if (!same) {
      h -= r.k - 1;
      w -= r.k - 1;
    }
  }
  r.dense_w = Uniform(rng, static_cast<size_t>(r.units) * c * h * w);
  r.dense_b = Uniform(rng, r.units);
  r.out_w = Uniform(rng, kNumActions * r.units);
  r.out_b = Uniform(rng, kNumActions);
  return r;
}

// How the reference's dense layers are written.
enum class DenseForm { kGemmTransB, kGemmPlain, kMatMulAdd, kTransposeMatMul };

// The graph of `r`: torch-style names, a Reshape with a Constant shape
// instead of Flatten when `reshape`.
Graph MakeGraph(const FactoryLayout& l, const Reference& r, DenseForm form,
                bool reshape) {
  Graph gr(l);
  std::string x = "input";
  int c = 5, h = l.rows, w = l.cols;
  for (int i = 0; i < r.layers; ++i) {
    const std::string p = absl::StrCat("net.", 2 * i);
    gr.Floats(p + ".weight", {r.f, c, r.k, r.k}, r.conv_w[i]);
    gr.Floats(p + ".bias", {r.f}, r.conv_b[i]);
    auto* conv = gr.Node("Conv", {x, p + ".weight", p + ".bias"}, p + ".conv");
    gr.Ints(conv, "kernel_shape", {r.k, r.k});
    gr.Ints(conv, "strides", {1, 1});
    gr.Ints(conv, "dilations", {1, 1});
    gr.Int(conv, "group", 1);
    const int pad = r.same ? (r.k - 1) / 2 : 0;
    gr.Ints(conv, "pads", {pad, pad, pad, pad});
    gr.Node("Relu", {p + ".conv"}, p + ".relu");
    x = p + ".relu";
    c = r.f;
    if (!r.same) {
      h -= r.k - 1;
      w -= r.k - 1;
    }
  }
  const int in = c * h * w;
  if (reshape) {
    gr.ConstantInts("shape", {-1, in});
    gr.Node("Reshape", {x, "shape"}, "flat");
  } else {
    gr.Int(gr.Node("Flatten", {x}, "flat"), "axis", 1);
  }
  auto transpose = [](const std::vector<float>& v, int rows, int cols) {
    std::vector<float> t(v.size());
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j) t[j * rows + i] = v[i * cols + j];
    return t;
  };
  auto dense = [&](const std::string& name, const std::string& from,
                   const std::vector<float>& wt, const std::vector<float>& b,
                   int units, int inputs, const std::string& out) {
    switch (form) {
      case DenseForm::kGemmTransB:
        gr.Floats(name + ".weight", {units, inputs}, wt);
        gr.Floats(name + ".bias", {units}, b);
        gr.Int(gr.Node("Gemm", {from, name + ".weight", name + ".bias"}, out),
               "transB", 1);
        break;
      case DenseForm::kGemmPlain:
        gr.Floats(name + ".weight", {inputs, units},
                  transpose(wt, units, inputs));
        gr.Floats(name + ".bias", {1, units}, b);
        gr.Node("Gemm", {from, name + ".weight", name + ".bias"}, out);
        break;
      case DenseForm::kMatMulAdd:
        gr.Floats(name + ".weight", {inputs, units},
                  transpose(wt, units, inputs));
        gr.Floats(name + ".bias", {units}, b);
        gr.Node("MatMul", {from, name + ".weight"}, out + ".mm");
        gr.Node("Add", {name + ".bias", out + ".mm"}, out);
        break;
      case DenseForm::kTransposeMatMul:
        gr.Floats(name + ".weight", {units, inputs}, wt);
        gr.Floats(name + ".bias", {units}, b);
        gr.Node("Transpose", {name + ".weight"}, name + ".t");
        gr.Node("MatMul", {from, name + ".t"}, out + ".mm");
        gr.Node("Add", {out + ".mm", name + ".bias"}, out);
        break;
    }
  };
  dense("fc1", "flat", r.dense_w, r.dense_b, r.units, in, "fc1.out");
  gr.Node("Relu", {"fc1.out"}, "fc1.relu");
  dense("fc2", "fc1.relu", r.out_w, r.out_b, kNumActions, r.units, "q");
  gr.Output("q", kNumActions);
  return gr;
}

// The imported network's Q-values on start observations of a few scenarios
// agree with the reference's (the same sums in another order and
// precision) and pick the same action.
void ExpectSameQ(const FactoryLayout& l, const Reference& r,
                 const std::string& bytes) {
  auto model = ModelFromOnnx(bytes, &l);
  ASSERT_TRUE(model.ok()) << model.status();
  auto net = NetworkFromModel(*model, l);
  ASSERT_TRUE(net.ok()) << net.status();
  const std::vector<uint64_t> masks = ScenarioSpace(l).EnumerateMasks();
  for (size_t i = 0; i < masks.size(); i += 5) {
    const Factory factory(l, masks[i]);
    std::vector<float> obs(net->input_size());
    factory.WriteObservation(factory.Initial(), obs.data());
    std::vector<float> q(kNumActions);
    net->Forward(obs, 1, absl::MakeSpan(q));
    const std::vector<double> want = r.Forward(obs);
    for (int a = 0; a < kNumActions; ++a) {
      EXPECT_NEAR(q[a], want[a], 1e-4) << "scenario " << i << " action " << a;
    }
  }
}

TEST(OnnxTest, TorchStyleGraphsGiveTheReferenceQValues) {
  const FactoryLayout l = Small();
  for (bool same : {true, false}) {
    const Reference r = MakeReference(l, same ? 2 : 1, same, same ? 5 : 6);
    for (DenseForm form :
         {DenseForm::kGemmTransB, DenseForm::kGemmPlain, DenseForm::kMatMulAdd,
          DenseForm::kTransposeMatMul}) {
      for (bool reshape : {false, true}) {
        SCOPED_TRACE(absl::StrCat("same ", same, " form ",
                                  static_cast<int>(form), " reshape ",
                                  reshape));
        ExpectSameQ(l, r, MakeGraph(l, r, form, reshape).Bytes());
      }
    }
  }
}

TEST(OnnxTest, AnMlpRunsBehindAnIdentityConv) {
  const FactoryLayout l = Small();
  const Reference r = MakeReference(l, 0, false, 9);
  ExpectSameQ(l, r, MakeGraph(l, r, DenseForm::kGemmTransB, false).Bytes());
  auto model =
      ModelFromOnnx(MakeGraph(l, r, DenseForm::kGemmTransB, false).Bytes(), &l);
  ASSERT_TRUE(model.ok());
  EXPECT_EQ(model->network().kernel(), 1);
  EXPECT_EQ(model->network().filters(), 5);
}

TEST(OnnxTest, NewerIrVersionsAreCheckedAsIr8) {
  const FactoryLayout l = Small();
  const Reference r = MakeReference(l, 1, true, 2);
  Graph g = MakeGraph(l, r, DenseForm::kGemmTransB, false);
  g.m.set_ir_version(9);  // what torch >= 2.1 writes
  ExpectSameQ(l, r, g.Bytes());
  g.m.set_ir_version(11);
  auto refused = ModelFromOnnx(g.Bytes(), &l);
  ASSERT_FALSE(refused.ok());
  EXPECT_THAT(refused.status().message(), HasSubstr("IR version 11"));
}

// ---- Refusals.

std::string Refusal(const std::string& bytes, const FactoryLayout& l) {
  auto m = ModelFromOnnx(bytes, &l);
  EXPECT_FALSE(m.ok());
  if (m.ok()) return "";
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  return std::string(m.status().message());
}

TEST(OnnxTest, AnotherOpIsRefusedByNodeAndOp) {
  const FactoryLayout l = Small();
  Graph g =
      MakeGraph(l, MakeReference(l, 1, true, 3), DenseForm::kGemmTransB, false);
  g.g->mutable_node(1)->set_op_type("Sigmoid");
  const std::string e = Refusal(g.Bytes(), l);
  EXPECT_THAT(e, HasSubstr("node '/Relu_2' (Sigmoid)"));
  EXPECT_THAT(e, HasSubstr(kOnnxAllowedOps));
}

TEST(OnnxTest, AShapeComputedInTheGraphIsRefusedWithAHint) {
  const FactoryLayout l = Small();
  Graph g =
      MakeGraph(l, MakeReference(l, 1, true, 3), DenseForm::kGemmTransB, true);
  // What x.view(x.size(0), -1) becomes with a dynamic batch.
  auto* shape = g.g->mutable_node(2);  // the Constant
  shape->set_op_type("Shape");
  shape->clear_attribute();
  shape->add_input("net.0.relu");
  const std::string e = Refusal(g.Bytes(), l);
  EXPECT_THAT(e, HasSubstr("(Shape): op not allowed"));
  EXPECT_THAT(e, HasSubstr("torch.flatten(x, 1) or nn.Flatten()"));
}

TEST(OnnxTest, WrongShapesAndSizesAreRefusedBeforeAnyModelExists) {
  const FactoryLayout l = Small();
  const Reference r = MakeReference(l, 2, true, 4);
  {  // The default layout's 7x8 input against the small 3x5 one.
    Graph g =
        MakeGraph(DefaultLayout(), MakeReference(DefaultLayout(), 1, true, 4),
                  DenseForm::kGemmTransB, false);
    EXPECT_THAT(Refusal(g.Bytes(), l),
                HasSubstr("graph input 'input': shape [batch_size, 5, 7, 8]; "
                          "allowed: float [N, 5, 3, 5]"));
  }
  {  // A dynamic row count.
    Graph g = MakeGraph(l, r, DenseForm::kGemmTransB, false);
    g.g->mutable_input(0)
        ->mutable_type()
        ->mutable_tensor_type()
        ->mutable_shape()
        ->mutable_dim(2)
        ->set_dim_param("rows");
    EXPECT_THAT(Refusal(g.Bytes(), l), HasSubstr("[batch_size, 5, rows, 5]"));
  }
  {  // A static batch of 32.
    Graph g = MakeGraph(l, r, DenseForm::kGemmTransB, false);
    g.g->mutable_input(0)
        ->mutable_type()
        ->mutable_tensor_type()
        ->mutable_shape()
        ->mutable_dim(0)
        ->set_dim_value(32);
    EXPECT_THAT(Refusal(g.Bytes(), l), HasSubstr("N symbolic or 1"));
  }
  {  // A weight with values missing: its dims promise more.
    Graph g = MakeGraph(l, r, DenseForm::kGemmTransB, false);
    for (auto& t : *g.g->mutable_initializer()) {
      if (t.name() == "fc1.weight") t.mutable_float_data()->RemoveLast();
    }
    EXPECT_THAT(Refusal(g.Bytes(), l), HasSubstr("fc1.weight"));
  }
  {  // Five outputs instead of six.
    Graph g = MakeGraph(l, r, DenseForm::kGemmTransB, false);
    for (auto& t : *g.g->mutable_initializer()) {
      if (t.name() == "fc2.weight") {
        t.set_dims(0, 5);
        t.mutable_float_data()->Truncate(5 * r.units);
      }
      if (t.name() == "fc2.bias") {
        t.set_dims(0, 5);
        t.mutable_float_data()->Truncate(5);
      }
    }
    g.g->mutable_output(0)
        ->mutable_type()
        ->mutable_tensor_type()
        ->mutable_shape()
        ->mutable_dim(1)
        ->set_dim_value(5);
    const std::string e = Refusal(g.Bytes(), l);
    EXPECT_THAT(e, HasSubstr("(Gemm): 5 outputs; allowed: 6"));
  }
  {  // Strided conv.
    Graph g = MakeGraph(l, r, DenseForm::kGemmTransB, false);
    g.g->mutable_node(0)->mutable_attribute(1)->set_ints(0, 2);
    g.g->mutable_node(0)->mutable_attribute(1)->set_ints(1, 2);
    EXPECT_EQ(Refusal(g.Bytes(), l),
              "node '/Conv_1' (Conv): strides [2, 2]; allowed: [1, 1]");
  }
  {  // A missing Relu after a conv layer.
    Graph g = MakeGraph(l, r, DenseForm::kGemmTransB, false);
    auto* relu = g.g->mutable_node(1);
    relu->set_op_type("Identity");
    EXPECT_THAT(Refusal(g.Bytes(), l),
                HasSubstr("follows a Conv layer without its Relu"));
  }
  {  // A second output.
    Graph g = MakeGraph(l, r, DenseForm::kGemmTransB, false);
    g.Output("fc1.relu", r.units);
    EXPECT_THAT(Refusal(g.Bytes(), l), HasSubstr("2 outputs; allowed: one"));
  }
  {  // A branch: the second conv reads the input again.
    Graph g = MakeGraph(l, r, DenseForm::kGemmTransB, false);
    g.g->mutable_node(2)->set_input(0, "input");
    EXPECT_THAT(Refusal(g.Bytes(), l),
                HasSubstr("node '/Conv_3' (Conv): reads 'input', which is "
                          "neither a constant nor the output of the layer "
                          "before"));
  }
}

TEST(OnnxTest, DifferentFiltersPerLayerAreRefusedNamingTheNode) {
  const FactoryLayout l = Small();
  Reference r = MakeReference(l, 2, true, 4);
  Graph g = MakeGraph(l, r, DenseForm::kGemmTransB, false);
  // A third conv layer of 3 filters on the second's output.
  Rng rng = Rng::Derive(1, "x");
  g.Floats("net.4.weight", {3, 4, 3, 3}, Uniform(rng, 3 * 4 * 9));
  onnx::NodeProto conv;
  conv.set_name("/net/net.4/Conv");
  conv.set_op_type("Conv");
  conv.add_input("net.2.relu");
  conv.add_input("net.4.weight");
  conv.add_output("net.4.conv");
  // Insert it before the flatten (node 4): the flatten now reads its output.
  auto* nodes = g.g->mutable_node();
  *nodes->Add() = conv;
  for (int i = nodes->size() - 1; i > 4; --i) nodes->SwapElements(i, i - 1);
  g.g->mutable_node(5)->set_input(0, "net.4.conv");
  const std::string e = Refusal(g.Bytes(), l);
  EXPECT_THAT(e, HasSubstr("node '/net/net.4/Conv' (Conv): 3 filters"));
  EXPECT_THAT(e, HasSubstr("the same filters and kernel in every Conv layer"));
}

TEST(OnnxTest, TruncatedAndCorruptFilesAreClearErrors) {
  const FactoryLayout l = Small();
  const std::string bytes = MustExport(Trained(l, 0));
  for (size_t cut : {size_t{0}, size_t{1}, bytes.size() / 3, bytes.size() / 2,
                     bytes.size() - 1}) {
    const std::string e = Refusal(bytes.substr(0, cut), l);
    EXPECT_FALSE(e.empty()) << cut;
  }
  EXPECT_THAT(Refusal("this is not an ONNX file at all", l),
              HasSubstr("not an ONNX model"));
  std::string flipped = bytes;
  for (size_t i = 0; i < flipped.size(); i += 97) flipped[i] ^= 0x5a;
  auto m = ModelFromOnnx(flipped, &l);  // error or model; never a crash
  if (m.ok()) {
    EXPECT_TRUE(NetworkFromModel(*m, l).ok());
  }
}

TEST(OnnxTest, ALayoutGivenMustMatchTheStoredOne) {
  const FactoryLayout l = Small();
  const std::string bytes = MustExport(Trained(l, 0));
  EXPECT_TRUE(ModelFromOnnx(bytes, &l).ok());
  FactoryLayout longer = l;
  ASSERT_TRUE(SetMaxSteps(99, &longer).ok());
  EXPECT_THAT(Refusal(bytes, longer),
              HasSubstr("is not the one stored in the file's metadata_props"));
}

}  // namespace
}  // namespace scoe
