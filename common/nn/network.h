// The Q-network of SPEC section 3 (conv layers, a ReLU dense layer, a linear
// output) with its own gradients, plus Adam and the DQN loss (included from
// adam.h and loss.h, so this header is all a caller needs). float32,
// single-threaded: each Network owns its parameters, gradients and every
// workspace, and is not thread-safe; give each thread its own copy.
//
// Parameter order (params() and grads()), Keras channels_last layout:
//   for each conv layer i: "conv<i>/kernel" [kh][kw][in][out], "conv<i>/bias"
//   "dense/kernel" [in][units] with `in` flattened as (y, x, channel),
//   "dense/bias", "output/kernel" [units][outputs], "output/bias".
// param_layout() lists the blocks with their offsets.
#ifndef SCOE_COMMON_NN_NETWORK_H_
#define SCOE_COMMON_NN_NETWORK_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "common/base/rng.h"
#include "common/nn/adam.h"
#include "common/nn/gemm.h"
#include "common/nn/layers.h"
#include "common/nn/loss.h"

namespace scoe::nn {

// conv_layers x (kernel x kernel conv, stride 1, `filters` filters, ReLU),
// then dense `dense_units` ReLU, then dense `outputs` linear.
struct NetworkConfig {
  int in_channels = 5;  // input planes; [1, 1024]
  int height = 7;       // input rows; [1, 1024]
  int width = 8;        // input columns; [1, 1024]
  int conv_layers = 3;  // [0, 16]
  int filters = 64;     // per conv layer; [1, 4096]
  int kernel = 3;       // square, odd or even; [1, 15]
  Padding padding = Padding::kValid;
  int dense_units = 128;  // [1, 65536]
  int outputs = 6;        // Q-values, one per action; [1, 65536]
};

// Names the offending field and its allowed range (e.g. 'valid' padding that
// shrinks the map to nothing).
absl::Status ValidateNetworkConfig(const NetworkConfig& config);
// The number of parameters a Network of `config` has, computed without
// building it (readers check a file's parameter count against it before
// allocating). `config` must be valid.
int64_t ParamCount(const NetworkConfig& config);

// How InitParams draws weights; biases always start at zero.
enum class WeightInit {
  // U(-a, a), a = sqrt(6 / (fan_in + fan_out)): the Keras default, which the
  // paper's Keras-era tools would have used.
  kGlorotUniform,
  // U(-a, a), a = sqrt(6 / fan_in).
  kHeUniform,
};

// One named block of the flat parameter vector.
struct ParamBlock {
  std::string name;  // e.g. "conv0/kernel"
  int offset;        // in floats
  int size;          // in floats
};

class Network {
 public:
  // `config` must be valid (checked).
  explicit Network(const NetworkConfig& config);

  // Copies everything, workspaces included; CopyParamsFrom copies only the
  // parameters and is the cheap way to refresh a target network.
  Network(const Network&) = default;
  Network& operator=(const Network&) = default;
  void CopyParamsFrom(const Network& other);  // same config (checked)

  const NetworkConfig& config() const { return config_; }
  int input_size() const { return input_size_; }  // C * H * W
  int num_params() const { return static_cast<int>(params_.size()); }
  absl::Span<float> params() {
    return absl::MakeSpan(params_.data(), params_.size());
  }
  absl::Span<const float> params() const {
    return absl::MakeConstSpan(params_.data(), params_.size());
  }
  absl::Span<const float> grads() const {
    return absl::MakeConstSpan(grads_.data(), grads_.size());
  }
  const std::vector<ParamBlock>& param_layout() const { return layout_; }
  // Multiply-adds x 2 of one sample's forward pass.
  double forward_flops_per_sample() const;

  // Deterministic given the rng state.
  void InitParams(Rng& rng, WeightInit init = WeightInit::kGlorotUniform);

  // Grows the forward (and, if `backward`, the backward) workspaces for
  // `batch` now, so that the first call at that size does not allocate.
  void Reserve(int batch, bool backward = true);

  // input: batch x [C][H][W] row-major floats; output: batch x outputs.
  // Keeps what Backward needs. Workspaces grow only when batch exceeds the
  // largest batch seen; in steady state nothing is allocated.
  void Forward(absl::Span<const float> input, int batch,
               absl::Span<float> output);
  // output_grad: d(loss)/d(output) of the last Forward (batch x outputs), for
  // the same batch. Overwrites grads().
  void Backward(absl::Span<const float> output_grad, int batch);
  // As above, and also writes d(loss)/d(input) (batch x [C][H][W]).
  void Backward(absl::Span<const float> output_grad, int batch,
                absl::Span<float> input_grad);

 private:
  void GrowForward(int batch);
  void GrowBackward(int batch, bool input_grad);
  void BackwardImpl(absl::Span<const float> output_grad, int batch,
                    float* input_grad);
  const float* DenseInput() const;

  NetworkConfig config_;
  int input_size_;
  std::vector<Conv2D> convs_;
  Dense dense_;
  Dense output_;
  std::vector<int> conv_offsets_;  // into params_
  int dense_offset_;
  int output_offset_;
  std::vector<ParamBlock> layout_;

  Eigen::VectorXf params_;
  Eigen::VectorXf grads_;

  // Forward workspaces, sized for forward_capacity_ samples.
  int forward_capacity_ = 0;
  int last_batch_ = 0;  // batch of the last Forward; 0 before any
  Eigen::VectorXf input_nhwc_;
  // Samples per pass through the layers in Forward (see network.cc).
  static constexpr int kForwardChunk = 32;
  // im2col of each conv layer's input, for one chunk.
  std::vector<Eigen::VectorXf> cols_;
  std::vector<Eigen::VectorXf> acts_;  // each conv layer's output
  Eigen::VectorXf hidden_;             // the dense layer's output
  // Backward workspaces, sized for backward_capacity_ samples.
  int backward_capacity_ = 0;
  bool has_input_grad_space_ = false;
  Eigen::VectorXf dhidden_;
  std::vector<Eigen::VectorXf> dacts_;
  Eigen::VectorXf dcol_;
  Eigen::VectorXf bcol_;  // im2col recomputed for batches over one chunk
  Eigen::VectorXf dinput_nhwc_;
  GemmWorkspace gemm_;
};

}  // namespace scoe::nn

#endif  // SCOE_COMMON_NN_NETWORK_H_
