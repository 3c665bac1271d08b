// See network.h.
#include "common/nn/network.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "absl/base/internal/raw_logging.h"
#include "absl/strings/str_cat.h"

namespace scoe::nn {
namespace {

absl::Status CheckRange(const char* field, int value, int lo, int hi) {
  if (value < lo || value > hi) {
    return absl::InvalidArgumentError(
        absl::StrCat("NetworkConfig.", field, " = ", value, " is outside [", lo,
                     ", ", hi, "]"));
  }
  return absl::OkStatus();
}

void Grow(Eigen::VectorXf& buffer, int64_t size) {
  if (buffer.size() < size) buffer.resize(size);
}

// input: batch x [C][HW]; out: batch x [HW][C].
void NchwToNhwc(const float* in, int batch, int c, int hw, float* out) {
  for (int b = 0; b < batch; ++b) {
    const float* src = in + static_cast<size_t>(b) * c * hw;
    float* dst = out + static_cast<size_t>(b) * c * hw;
    for (int ch = 0; ch < c; ++ch) {
      for (int p = 0; p < hw; ++p) dst[p * c + ch] = src[ch * hw + p];
    }
  }
}

void NhwcToNchw(const float* in, int batch, int c, int hw, float* out) {
  for (int b = 0; b < batch; ++b) {
    const float* src = in + static_cast<size_t>(b) * c * hw;
    float* dst = out + static_cast<size_t>(b) * c * hw;
    for (int ch = 0; ch < c; ++ch) {
      for (int p = 0; p < hw; ++p) dst[ch * hw + p] = src[p * c + ch];
    }
  }
}

}  // namespace

int64_t ParamCount(const NetworkConfig& config) {
  int64_t h = config.height, w = config.width;
  if (config.padding == Padding::kValid) {
    const int shrink = config.kernel - 1;
    h = std::max<int64_t>(0, h - shrink * config.conv_layers);
    w = std::max<int64_t>(0, w - shrink * config.conv_layers);
  }
  const int64_t channels =
      config.conv_layers > 0 ? config.filters : config.in_channels;
  const int64_t kernel_area = int64_t{config.kernel} * config.kernel;
  return (config.conv_layers > 0
              ? (kernel_area * config.in_channels + 1) * config.filters
              : 0) +
         (config.conv_layers > 0 ? config.conv_layers - 1 : 0) *
             (kernel_area * config.filters + 1) * config.filters +
         (h * w * channels + 1) * config.dense_units +
         (int64_t{config.dense_units} + 1) * config.outputs;
}

absl::Status ValidateNetworkConfig(const NetworkConfig& config) {
  for (absl::Status s :
       {CheckRange("in_channels", config.in_channels, 1, 1024),
        CheckRange("height", config.height, 1, 1024),
        CheckRange("width", config.width, 1, 1024),
        CheckRange("conv_layers", config.conv_layers, 0, 16),
        CheckRange("filters", config.filters, 1, 4096),
        CheckRange("kernel", config.kernel, 1, 15),
        CheckRange("dense_units", config.dense_units, 1, 65536),
        CheckRange("outputs", config.outputs, 1, 65536)}) {
    if (!s.ok()) return s;
  }
  if (config.padding != Padding::kValid && config.padding != Padding::kSame) {
    return absl::InvalidArgumentError(
        "NetworkConfig.padding must be kValid or kSame");
  }
  if (config.padding == Padding::kValid) {
    const int64_t h = config.height, w = config.width;
    const int shrink = config.kernel - 1;
    if (h - shrink * config.conv_layers < 1 ||
        w - shrink * config.conv_layers < 1) {
      return absl::InvalidArgumentError(absl::StrCat(
          "NetworkConfig.conv_layers = ", config.conv_layers,
          " with kernel = ", config.kernel, " and 'valid' padding shrinks the ",
          config.height, "x", config.width,
          " input to nothing; with 'valid' padding need conv_layers * (kernel "
          "- 1) < min(height, width), i.e. conv_layers <= ",
          shrink == 0 ? 16 : (std::min(h, w) - 1) / shrink,
          ", or use 'same' padding"));
    }
  }
  const int64_t params = ParamCount(config);
  if (params > (int64_t{1} << 28)) {
    return absl::InvalidArgumentError(
        absl::StrCat("NetworkConfig describes ", params,
                     " parameters; at most 2^28 are allowed"));
  }
  return absl::OkStatus();
}

Network::Network(const NetworkConfig& config)
    : config_(config),
      input_size_(config.in_channels * config.height * config.width),
      dense_(1, 1),
      output_(1, 1) {
  ABSL_RAW_CHECK(ValidateNetworkConfig(config).ok(), "invalid NetworkConfig");
  int channels = config.in_channels, h = config.height, w = config.width;
  int offset = 0;
  auto add_block = [&](std::string name, int size) {
    layout_.push_back({std::move(name), offset, size});
    offset += size;
  };
  for (int i = 0; i < config.conv_layers; ++i) {
    convs_.emplace_back(channels, h, w, config.filters, config.kernel,
                        config.padding);
    const Conv2D& conv = convs_.back();
    conv_offsets_.push_back(offset);
    add_block(absl::StrCat("conv", i, "/kernel"),
              conv.patch_size() * conv.filters());
    add_block(absl::StrCat("conv", i, "/bias"), conv.filters());
    channels = conv.filters();
    h = conv.out_height();
    w = conv.out_width();
  }
  dense_ = Dense(channels * h * w, config.dense_units);
  dense_offset_ = offset;
  add_block("dense/kernel", dense_.inputs() * dense_.units());
  add_block("dense/bias", dense_.units());
  output_ = Dense(config.dense_units, config.outputs);
  output_offset_ = offset;
  add_block("output/kernel", output_.inputs() * output_.units());
  add_block("output/bias", output_.units());
  params_ = Eigen::VectorXf::Zero(offset);
  grads_ = Eigen::VectorXf::Zero(offset);
  cols_.resize(convs_.size());
  acts_.resize(convs_.size());
  dacts_.resize(convs_.size());
}

void Network::CopyParamsFrom(const Network& other) {
  ABSL_RAW_CHECK(other.params_.size() == params_.size() &&
                     other.layout_.size() == layout_.size(),
                 "CopyParamsFrom: different network shapes");
  params_ = other.params_;
}

double Network::forward_flops_per_sample() const {
  double flops = dense_.flops_per_sample() + output_.flops_per_sample();
  for (const Conv2D& conv : convs_) flops += conv.flops_per_sample();
  return flops;
}

void Network::InitParams(Rng& rng, WeightInit init) {
  params_.setZero();
  auto fill = [&](int offset, int size, double fan_in, double fan_out) {
    const double denom =
        init == WeightInit::kGlorotUniform ? fan_in + fan_out : fan_in;
    const float limit = static_cast<float>(std::sqrt(6.0 / denom));
    for (int i = 0; i < size; ++i) {
      params_[offset + i] = (2.0f * rng.UniformFloat() - 1.0f) * limit;
    }
  };
  for (size_t i = 0; i < convs_.size(); ++i) {
    const Conv2D& conv = convs_[i];
    const double area = double{1} * conv.kernel() * conv.kernel();
    fill(conv_offsets_[i], conv.patch_size() * conv.filters(),
         area * conv.in_channels(), area * conv.filters());
  }
  fill(dense_offset_, dense_.inputs() * dense_.units(), dense_.inputs(),
       dense_.units());
  fill(output_offset_, output_.inputs() * output_.units(), output_.inputs(),
       output_.units());
}

void Network::GrowForward(int batch) {
  if (batch <= forward_capacity_) return;
  Grow(input_nhwc_, int64_t{batch} * input_size_);
  const int64_t col_batch = std::min(batch, kForwardChunk);
  for (size_t i = 0; i < convs_.size(); ++i) {
    Grow(cols_[i], col_batch * convs_[i].col_size());
    Grow(acts_[i], int64_t{batch} * convs_[i].out_size());
  }
  Grow(hidden_, int64_t{batch} * dense_.units());
  forward_capacity_ = batch;
}

void Network::GrowBackward(int batch, bool input_grad) {
  if (batch > backward_capacity_) {
    Grow(dhidden_, int64_t{batch} * dense_.units());
    int64_t max_col = 0;
    for (size_t i = 0; i < convs_.size(); ++i) {
      Grow(dacts_[i], int64_t{batch} * convs_[i].out_size());
      max_col = std::max<int64_t>(max_col, convs_[i].col_size());
    }
    Grow(dcol_, int64_t{batch} * max_col);
    // Forward keeps im2col only for one chunk; larger batches recompute it.
    if (batch > kForwardChunk) Grow(bcol_, int64_t{batch} * max_col);
    backward_capacity_ = batch;
    has_input_grad_space_ = false;
  }
  if (input_grad && !has_input_grad_space_) {
    Grow(dinput_nhwc_, int64_t{backward_capacity_} * input_size_);
    has_input_grad_space_ = true;
  }
}

void Network::Reserve(int batch, bool backward) {
  ABSL_RAW_CHECK(batch >= 1, "Reserve: batch must be positive");
  GrowForward(batch);
  if (backward) GrowBackward(batch, /*input_grad=*/false);
}

const float* Network::DenseInput() const {
  return convs_.empty() ? input_nhwc_.data() : acts_.back().data();
}

void Network::Forward(absl::Span<const float> input, int batch,
                      absl::Span<float> output) {
  ABSL_RAW_CHECK(batch >= 1, "Forward: batch must be positive");
  ABSL_RAW_CHECK(input.size() == static_cast<size_t>(batch) * input_size_,
                 "Forward: input size is not batch * input_size()");
  ABSL_RAW_CHECK(output.size() == static_cast<size_t>(batch) * config_.outputs,
                 "Forward: output size is not batch * outputs");
  GrowForward(batch);
  NchwToNhwc(input.data(), batch, config_.in_channels,
             config_.height * config_.width, input_nhwc_.data());
  // Chunks of samples keep each layer's im2col matrix and output in L2
  // between the gather and the GEMM; a whole batch of 500 would not fit.
  for (int start = 0; start < batch; start += kForwardChunk) {
    const int n = std::min(kForwardChunk, batch - start);
    const float* in = input_nhwc_.data() + int64_t{start} * input_size_;
    for (size_t i = 0; i < convs_.size(); ++i) {
      float* out = acts_[i].data() + int64_t{start} * convs_[i].out_size();
      convs_[i].Forward(params_.data() + conv_offsets_[i], in, n,
                        /*relu=*/true, cols_[i].data(), out, gemm_);
      in = out;
    }
    float* hidden = hidden_.data() + int64_t{start} * dense_.units();
    dense_.Forward(params_.data() + dense_offset_, in, n, /*relu=*/true, hidden,
                   gemm_);
    output_.Forward(params_.data() + output_offset_, hidden, n,
                    /*relu=*/false,
                    output.data() + int64_t{start} * config_.outputs, gemm_);
  }
  last_batch_ = batch;
}

void Network::Backward(absl::Span<const float> output_grad, int batch) {
  BackwardImpl(output_grad, batch, nullptr);
}

void Network::Backward(absl::Span<const float> output_grad, int batch,
                       absl::Span<float> input_grad) {
  ABSL_RAW_CHECK(input_grad.size() == static_cast<size_t>(batch) * input_size_,
                 "Backward: input_grad size is not batch * input_size()");
  BackwardImpl(output_grad, batch, input_grad.data());
}

void Network::BackwardImpl(absl::Span<const float> output_grad, int batch,
                           float* input_grad) {
  ABSL_RAW_CHECK(batch == last_batch_,
                 "Backward: batch differs from the last Forward");
  ABSL_RAW_CHECK(
      output_grad.size() == static_cast<size_t>(batch) * config_.outputs,
      "Backward: output_grad size is not batch * outputs");
  GrowBackward(batch, input_grad != nullptr);
  float* grads = grads_.data();
  output_.Backward(params_.data() + output_offset_, hidden_.data(),
                   output_grad.data(), batch, grads + output_offset_,
                   dhidden_.data(), gemm_);
  const int hidden_size = batch * dense_.units();
  ReluBackward(hidden_.data(), dhidden_.data(), hidden_size, dhidden_.data());
  // With no conv layers the dense layer's input is the network input.
  float* ddense_in =
      convs_.empty() ? (input_grad != nullptr ? dinput_nhwc_.data() : nullptr)
                     : dacts_.back().data();
  dense_.Backward(params_.data() + dense_offset_, DenseInput(), dhidden_.data(),
                  batch, grads + dense_offset_, ddense_in, gemm_);
  for (int i = static_cast<int>(convs_.size()) - 1; i >= 0; --i) {
    const Conv2D& conv = convs_[i];
    const int n = batch * conv.out_size();
    ReluBackward(acts_[i].data(), dacts_[i].data(), n, dacts_[i].data());
    float* din = i > 0
                     ? dacts_[i - 1].data()
                     : (input_grad != nullptr ? dinput_nhwc_.data() : nullptr);
    const float* col = cols_[i].data();
    if (batch > kForwardChunk) {
      conv.Im2Col(i > 0 ? acts_[i - 1].data() : input_nhwc_.data(), batch,
                  bcol_.data());
      col = bcol_.data();
    }
    conv.Backward(params_.data() + conv_offsets_[i], col, dacts_[i].data(),
                  batch, grads + conv_offsets_[i], dcol_.data(), din, gemm_);
  }
  if (input_grad != nullptr) {
    NhwcToNchw(dinput_nhwc_.data(), batch, config_.in_channels,
               config_.height * config_.width, input_grad);
  }
}

}  // namespace scoe::nn
