// See layers.h.
#include "common/nn/layers.h"

#include <algorithm>
#include <cstring>

#include "absl/base/internal/raw_logging.h"

namespace scoe::nn {

Conv2D::Conv2D(int in_channels, int height, int width, int filters, int kernel,
               Padding padding)
    : in_channels_(in_channels),
      height_(height),
      width_(width),
      filters_(filters),
      kernel_(kernel) {
  if (padding == Padding::kSame) {
    pad_top_ = pad_left_ = (kernel - 1) / 2;
    out_height_ = height;
    out_width_ = width;
  } else {
    pad_top_ = pad_left_ = 0;
    out_height_ = height - kernel + 1;
    out_width_ = width - kernel + 1;
  }
  ABSL_RAW_CHECK(in_channels > 0 && filters > 0 && kernel > 0 &&
                     out_height_ > 0 && out_width_ > 0,
                 "invalid Conv2D geometry");
}

void Conv2D::Im2Col(const float* in, int batch, float* col) const {
  const int c = in_channels_;
  const int k = kernel_;
  const size_t row_floats = static_cast<size_t>(k) * c;
  float* dst = col;
  for (int b = 0; b < batch; ++b) {
    const float* image = in + static_cast<size_t>(b) * in_size();
    for (int oy = 0; oy < out_height_; ++oy) {
      for (int ox = 0; ox < out_width_; ++ox) {
        const int ix0 = ox - pad_left_;
        const int lo = std::max(0, -ix0);
        const int hi = std::min(k, width_ - ix0);
        for (int ky = 0; ky < k; ++ky, dst += row_floats) {
          const int iy = oy + ky - pad_top_;
          if (iy < 0 || iy >= height_ || hi <= lo) {
            std::memset(dst, 0, row_floats * sizeof(float));
            continue;
          }
          if (lo > 0) std::memset(dst, 0, sizeof(float) * lo * c);
          std::memcpy(dst + lo * c,
                      image + (static_cast<size_t>(iy) * width_ + ix0 + lo) * c,
                      sizeof(float) * (hi - lo) * c);
          if (hi < k) {
            std::memset(dst + hi * c, 0, sizeof(float) * (k - hi) * c);
          }
        }
      }
    }
  }
}

void Conv2D::Col2Im(const float* dcol, int batch, float* din) const {
  const int c = in_channels_;
  const int k = kernel_;
  const size_t row_floats = static_cast<size_t>(k) * c;
  std::memset(din, 0, sizeof(float) * static_cast<size_t>(batch) * in_size());
  const float* src = dcol;
  for (int b = 0; b < batch; ++b) {
    float* image = din + static_cast<size_t>(b) * in_size();
    for (int oy = 0; oy < out_height_; ++oy) {
      for (int ox = 0; ox < out_width_; ++ox) {
        const int ix0 = ox - pad_left_;
        const int lo = std::max(0, -ix0);
        const int hi = std::min(k, width_ - ix0);
        for (int ky = 0; ky < k; ++ky, src += row_floats) {
          const int iy = oy + ky - pad_top_;
          if (iy < 0 || iy >= height_ || hi <= lo) continue;
          float* d = image + (static_cast<size_t>(iy) * width_ + ix0 + lo) * c;
          const float* s = src + lo * c;
          const int n = (hi - lo) * c;
          for (int i = 0; i < n; ++i) d[i] += s[i];
        }
      }
    }
  }
}

void Conv2D::Forward(const float* params, const float* in, int batch, bool relu,
                     float* col, float* out, GemmWorkspace& ws) const {
  const int n = batch * out_height_ * out_width_;
  const int k = patch_size();
  Im2Col(in, batch, col);
  ws.Gemm(Op::kNormal, Op::kNormal, filters_, n, k, params, filters_, col, k,
          out, filters_, /*accumulate=*/false,
          params + static_cast<size_t>(filters_) * k, relu);
}

void Conv2D::Backward(const float* params, const float* col, const float* dout,
                      int batch, float* dparams, float* dcol, float* din,
                      GemmWorkspace& ws) const {
  const int n = batch * out_height_ * out_width_;
  const int k = patch_size();
  ws.Gemm(Op::kNormal, Op::kTransposed, filters_, k, n, dout, filters_, col, k,
          dparams, filters_, /*accumulate=*/false);
  RowSums(dout, filters_, n, filters_,
          dparams + static_cast<size_t>(filters_) * k);
  if (din == nullptr) return;
  ws.Gemm(Op::kTransposed, Op::kNormal, k, n, filters_, params, filters_, dout,
          filters_, dcol, k, /*accumulate=*/false);
  Col2Im(dcol, batch, din);
}

void Dense::Forward(const float* params, const float* in, int batch, bool relu,
                    float* out, GemmWorkspace& ws) const {
  ws.Gemm(Op::kNormal, Op::kNormal, units_, batch, inputs_, params, units_, in,
          inputs_, out, units_, /*accumulate=*/false,
          params + static_cast<size_t>(units_) * inputs_, relu);
}

void Dense::Backward(const float* params, const float* in, const float* dout,
                     int batch, float* dparams, float* din,
                     GemmWorkspace& ws) const {
  ws.Gemm(Op::kNormal, Op::kTransposed, units_, inputs_, batch, dout, units_,
          in, inputs_, dparams, units_, /*accumulate=*/false);
  RowSums(dout, units_, batch, units_,
          dparams + static_cast<size_t>(units_) * inputs_);
  if (din == nullptr) return;
  ws.Gemm(Op::kTransposed, Op::kNormal, inputs_, batch, units_, params, units_,
          dout, units_, din, inputs_, /*accumulate=*/false);
}

void ReluForward(const float* in, int n, float* out) {
  for (int i = 0; i < n; ++i) out[i] = in[i] > 0.0f ? in[i] : 0.0f;
}

void ReluBackward(const float* out, const float* dout, int n, float* din) {
  for (int i = 0; i < n; ++i) din[i] = out[i] > 0.0f ? dout[i] : 0.0f;
}

}  // namespace scoe::nn
