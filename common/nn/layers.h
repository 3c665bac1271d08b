// The layers of the Q-network as stateless operators on caller-owned
// buffers, so a Network can own every workspace and tests can check each
// layer alone. Internal activation layout: a column-major matrix
// [channels x (batch * height * width)], i.e. NHWC, pixels of one sample
// consecutive; so each layer is one GEMM with the batch folded into N.
// Parameter layouts follow Keras (channels_last): a conv kernel is
// [kh][kw][in][out] then a bias [out]; a dense kernel is [in][out] then a
// bias [out]. Read as column-major matrices these are W (out x in).
#ifndef SCOE_COMMON_NN_LAYERS_H_
#define SCOE_COMMON_NN_LAYERS_H_

#include "common/nn/gemm.h"

namespace scoe::nn {

enum class Padding { kValid, kSame };

// 2-D convolution, stride 1, square kernel. 'same' pads (kernel-1)/2 on the
// top/left and the rest on the bottom/right, as TensorFlow does.
class Conv2D {
 public:
  Conv2D(int in_channels, int height, int width, int filters, int kernel,
         Padding padding);

  int in_channels() const { return in_channels_; }
  int height() const { return height_; }
  int width() const { return width_; }
  int filters() const { return filters_; }
  int kernel() const { return kernel_; }
  int out_height() const { return out_height_; }
  int out_width() const { return out_width_; }
  // Rows of the im2col matrix: kernel * kernel * in_channels.
  int patch_size() const { return kernel_ * kernel_ * in_channels_; }
  int in_size() const { return in_channels_ * height_ * width_; }
  int out_size() const { return filters_ * out_height_ * out_width_; }
  int num_params() const { return patch_size() * filters_ + filters_; }
  // patch_size() * out_height * out_width: floats of `col` per sample.
  int col_size() const { return patch_size() * out_height_ * out_width_; }
  double flops_per_sample() const {
    return 2.0 * patch_size() * filters_ * out_height_ * out_width_;
  }

  // out = W * im2col(in) + b, then ReLU if `relu`. `col` (col_size() per
  // sample) receives im2col(in) and is what Backward needs.
  void Forward(const float* params, const float* in, int batch, bool relu,
               float* col, float* out, GemmWorkspace& ws) const;
  // From d(loss)/d(pre-activation out) `dout`: overwrites the parameter
  // gradient `dparams`; if `din` is not null also writes d(loss)/d(in), using
  // `dcol` (col_size() per sample) as scratch.
  void Backward(const float* params, const float* col, const float* dout,
                int batch, float* dparams, float* dcol, float* din,
                GemmWorkspace& ws) const;

  void Im2Col(const float* in, int batch, float* col) const;
  // din = col2im(dcol): the adjoint of Im2Col.
  void Col2Im(const float* dcol, int batch, float* din) const;

 private:
  int in_channels_, height_, width_, filters_, kernel_;
  int pad_top_, pad_left_;
  int out_height_, out_width_;
};

// Fully connected: out (units x batch) = W * in (inputs x batch) + b.
class Dense {
 public:
  Dense(int inputs, int units) : inputs_(inputs), units_(units) {}

  int inputs() const { return inputs_; }
  int units() const { return units_; }
  int num_params() const { return inputs_ * units_ + units_; }
  double flops_per_sample() const { return 2.0 * inputs_ * units_; }

  void Forward(const float* params, const float* in, int batch, bool relu,
               float* out, GemmWorkspace& ws) const;
  // As Conv2D::Backward; `din` may be null.
  void Backward(const float* params, const float* in, const float* dout,
                int batch, float* dparams, float* din, GemmWorkspace& ws) const;

 private:
  int inputs_, units_;
};

// out = max(in, 0), elementwise over n floats; in == out is allowed.
void ReluForward(const float* in, int n, float* out);
// din = dout where out > 0, else 0; din == dout is allowed.
void ReluBackward(const float* out, const float* dout, int n, float* din);

}  // namespace scoe::nn

#endif  // SCOE_COMMON_NN_LAYERS_H_
