// Each layer alone: forward against a naive reference, and backward against
// central finite differences of L = sum(out * r) for a random r.
#include "common/nn/layers.h"

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "common/base/rng.h"
#include "gtest/gtest.h"
#include "tests/testing/nn_helpers.h"

namespace scoe::nn {
namespace {

using ::scoe::testing::Dot;
using ::scoe::testing::RandomVector;

// Central differences on every coordinate of x against `analytic`. The
// layers here are linear in each coordinate, so the difference is exact up to
// float rounding of the forward pass (~1e-7 relative), which with eps = 1e-2
// and O(10) losses bounds the error near 1e-4.
void ExpectGradientMatches(const std::function<double()>& loss,
                           std::vector<float>& x,
                           const std::vector<float>& analytic,
                           const std::string& what, float eps = 1e-2f) {
  ASSERT_EQ(x.size(), analytic.size());
  for (size_t i = 0; i < x.size(); ++i) {
    const float saved = x[i];
    x[i] = saved + eps;
    const double up = loss();
    const double hi = x[i];
    x[i] = saved - eps;
    const double down = loss();
    const double lo = x[i];
    x[i] = saved;
    const double numeric = (up - down) / (hi - lo);
    EXPECT_NEAR(analytic[i], numeric, 1e-3 + 1e-3 * std::abs(numeric))
        << what << " coordinate " << i;
  }
}

struct ConvCase {
  int in_channels, height, width, filters, kernel;
  Padding padding;
};

// out[b][y][x][f] = bias[f] + sum in[b][y+ky-pad][x+kx-pad][c] *
// kernel[ky][kx][c][f], zero outside the image.
std::vector<float> NaiveConv(const ConvCase& c, const Conv2D& conv,
                             const std::vector<float>& params,
                             const std::vector<float>& in, int batch) {
  const int ho = conv.out_height(), wo = conv.out_width();
  const int pad = c.padding == Padding::kSame ? (c.kernel - 1) / 2 : 0;
  const float* bias = params.data() + conv.patch_size() * c.filters;
  std::vector<float> out(static_cast<size_t>(batch) * conv.out_size());
  for (int b = 0; b < batch; ++b) {
    for (int y = 0; y < ho; ++y) {
      for (int x = 0; x < wo; ++x) {
        for (int f = 0; f < c.filters; ++f) {
          double s = bias[f];
          for (int ky = 0; ky < c.kernel; ++ky) {
            for (int kx = 0; kx < c.kernel; ++kx) {
              const int iy = y + ky - pad, ix = x + kx - pad;
              if (iy < 0 || iy >= c.height || ix < 0 || ix >= c.width) {
                continue;
              }
              for (int ch = 0; ch < c.in_channels; ++ch) {
                s +=
                    double{
                        in[((static_cast<size_t>(b) * c.height + iy) * c.width +
                            ix) *
                               c.in_channels +
                           ch]} *
                    params[((ky * c.kernel + kx) * c.in_channels + ch) *
                               c.filters +
                           f];
              }
            }
          }
          out[((static_cast<size_t>(b) * ho + y) * wo + x) * c.filters + f] =
              static_cast<float>(s);
        }
      }
    }
  }
  return out;
}

class ConvTest : public ::testing::TestWithParam<ConvCase> {};

TEST_P(ConvTest, ForwardMatchesNaiveAndGradientsMatchFiniteDifferences) {
  const ConvCase c = GetParam();
  const Conv2D conv(c.in_channels, c.height, c.width, c.filters, c.kernel,
                    c.padding);
  if (c.padding == Padding::kSame) {
    EXPECT_EQ(conv.out_height(), c.height);
    EXPECT_EQ(conv.out_width(), c.width);
  } else {
    EXPECT_EQ(conv.out_height(), c.height - c.kernel + 1);
    EXPECT_EQ(conv.out_width(), c.width - c.kernel + 1);
  }
  const int batch = 2;
  Rng rng(7);
  std::vector<float> params = RandomVector(rng, conv.num_params());
  std::vector<float> in = RandomVector(rng, batch * conv.in_size());
  const std::vector<float> r = RandomVector(rng, batch * conv.out_size());
  std::vector<float> col(batch * conv.col_size()), out(batch * conv.out_size());
  GemmWorkspace ws;

  conv.Forward(params.data(), in.data(), batch, /*relu=*/false, col.data(),
               out.data(), ws);
  const std::vector<float> expected = NaiveConv(c, conv, params, in, batch);
  for (size_t i = 0; i < out.size(); ++i) {
    ASSERT_NEAR(out[i], expected[i], 1e-4) << "output " << i;
  }

  std::vector<float> dparams(conv.num_params()), din(in.size());
  std::vector<float> dcol(col.size());
  conv.Backward(params.data(), col.data(), r.data(), batch, dparams.data(),
                dcol.data(), din.data(), ws);
  auto loss = [&] {
    conv.Forward(params.data(), in.data(), batch, /*relu=*/false, col.data(),
                 out.data(), ws);
    return Dot(out, r);
  };
  ExpectGradientMatches(loss, params, dparams, "params");
  ExpectGradientMatches(loss, in, din, "input");
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, ConvTest,
    ::testing::Values(ConvCase{3, 5, 6, 4, 3, Padding::kValid},
                      ConvCase{3, 5, 6, 4, 3, Padding::kSame},
                      ConvCase{2, 4, 5, 3, 2, Padding::kSame},   // asymmetric
                      ConvCase{2, 3, 4, 3, 5, Padding::kSame},   // pad > map
                      ConvCase{1, 3, 3, 2, 3, Padding::kValid},  // to 1x1
                      ConvCase{4, 3, 3, 4, 3, Padding::kSame},
                      ConvCase{1, 3, 3, 4, 3, Padding::kSame}));

TEST(DenseTest, ForwardMatchesNaiveAndGradientsMatchFiniteDifferences) {
  for (int batch : {1, 3}) {
    const Dense dense(7, 5);
    Rng rng(11);
    std::vector<float> params = RandomVector(rng, dense.num_params());
    std::vector<float> in = RandomVector(rng, batch * 7);
    const std::vector<float> r = RandomVector(rng, batch * 5);
    std::vector<float> out(batch * 5);
    GemmWorkspace ws;
    dense.Forward(params.data(), in.data(), batch, /*relu=*/false, out.data(),
                  ws);
    for (int b = 0; b < batch; ++b) {
      for (int u = 0; u < 5; ++u) {
        double s = params[35 + u];
        for (int i = 0; i < 7; ++i)
          s += double{in[b * 7 + i]} * params[i * 5 + u];
        ASSERT_NEAR(out[b * 5 + u], s, 1e-5);
      }
    }
    std::vector<float> dparams(dense.num_params()), din(in.size());
    dense.Backward(params.data(), in.data(), r.data(), batch, dparams.data(),
                   din.data(), ws);
    auto loss = [&] {
      dense.Forward(params.data(), in.data(), batch, /*relu=*/false, out.data(),
                    ws);
      return Dot(out, r);
    };
    ExpectGradientMatches(loss, params, dparams, "params");
    ExpectGradientMatches(loss, in, din, "input");
  }
}

TEST(ReluTest, ForwardAndGradientMatchFiniteDifferences) {
  Rng rng(3);
  std::vector<float> in(64);
  for (float& x : in) {
    // Keep clear of the kink at 0, where the derivative is undefined.
    x = (0.1f + rng.UniformFloat()) * (rng.Bernoulli(0.5) ? 1.0f : -1.0f);
  }
  const std::vector<float> r = RandomVector(rng, in.size());
  std::vector<float> out(in.size()), din(in.size());
  ReluForward(in.data(), in.size(), out.data());
  for (size_t i = 0; i < in.size(); ++i) {
    EXPECT_EQ(out[i], in[i] > 0 ? in[i] : 0.0f);
  }
  ReluBackward(out.data(), r.data(), in.size(), din.data());
  auto loss = [&] {
    ReluForward(in.data(), in.size(), out.data());
    return Dot(out, r);
  };
  ExpectGradientMatches(loss, in, din, "input", 1e-2f);

  // In place, as the network uses it.
  std::vector<float> inplace = r;
  ReluBackward(out.data(), inplace.data(), in.size(), inplace.data());
  EXPECT_EQ(inplace, din);
}

TEST(ConvTest, FusedReluEqualsSeparateRelu) {
  const Conv2D conv(5, 7, 8, 16, 3, Padding::kValid);
  Rng rng(5);
  const std::vector<float> params = RandomVector(rng, conv.num_params());
  const std::vector<float> in = RandomVector(rng, 3 * conv.in_size());
  std::vector<float> col(3 * conv.col_size()), a(3 * conv.out_size()),
      b(a.size());
  GemmWorkspace ws;
  conv.Forward(params.data(), in.data(), 3, true, col.data(), a.data(), ws);
  conv.Forward(params.data(), in.data(), 3, false, col.data(), b.data(), ws);
  ReluForward(b.data(), b.size(), b.data());
  EXPECT_EQ(a, b);
}

}  // namespace
}  // namespace scoe::nn
