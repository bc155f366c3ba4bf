#pragma once
// ENet (Paszke, Chaurasia, Kim, Culurciello, "ENet: A Deep Neural Network Architecture for
// Real-Time Semantic Segmentation", arXiv:1606.02147, 2016), Table 1, in libtorch's C++ API.
//
// Private to perception_enet (the training tool and the tests see it through
// autopilot::perception_enet_internal); the public interface is road_segmenter.hpp.
//
// Input: float32 NCHW, normalised RGB (NormalizeRgb), height and width divisible by 8.
// Output: float32 logits N x classes x H x W.
//
// Layout as the paper and its reference Torch7 code: projection ratio 4 of the block's output
// channels; 1x1 projections without bias, 3x3 / transposed convolutions with bias; batch norm with
// eps 1e-3; PReLU with one slope per channel; spatial dropout 0.01 in stage 1, 0.1 after it.
//
// Thread safety: a module is not safe to call from two threads at once.

#include <torch/torch.h>

#include <cstdint>
#include <vector>

namespace autopilot::perception::enet {

inline constexpr double kBatchNormEps = 1e-3;
inline constexpr int64_t kSizeMultiple = 8;  // three 2x downsamplings

// A convolution (or transposed convolution) followed by batch norm, foldable into one
// convolution with bias: w' = w * g / sqrt(v + eps), b' = (b - m) * g / sqrt(v + eps) + beta.
struct ConvBnOptions {
  int64_t in = 0;
  int64_t out = 0;
  std::vector<int64_t> kernel = {3, 3};
  std::vector<int64_t> stride = {1, 1};
  std::vector<int64_t> padding = {0, 0};
  std::vector<int64_t> dilation = {1, 1};
  bool bias = false;
  bool transposed = false;  // ConvTranspose2d, output_padding = stride - 1
};

class ConvBnImpl : public torch::nn::Module {
 public:
  explicit ConvBnImpl(const ConvBnOptions& options);
  torch::Tensor forward(const torch::Tensor& x);
  // Merges the batch norm (running statistics) into folded weights; afterwards forward() runs
  // one convolution. Only for inference: training a folded module is refused.
  void Fold();
  bool folded() const { return folded_; }
  // Re-lays the folded weights out in `format` (the module's parameters are done by Enet).
  void ToMemoryFormat(torch::MemoryFormat format);

 private:
  ConvBnOptions options_;
  torch::nn::Conv2d conv_{nullptr};
  torch::nn::ConvTranspose2d deconv_{nullptr};
  torch::nn::BatchNorm2d bn_{nullptr};
  bool folded_ = false;
  torch::Tensor folded_weight_;
  torch::Tensor folded_bias_;
};
TORCH_MODULE(ConvBn);

enum class BottleneckKind { kRegular, kDilated, kAsymmetric, kDownsampling };

// Regular / dilated / asymmetric / downsampling bottleneck (paper Fig. 2b). Downsampling: the
// main branch max-pools (indices kept for the decoder) and zero-pads the channels; the
// extension's first projection is a 2x2 convolution with stride 2.
class BottleneckImpl : public torch::nn::Module {
 public:
  BottleneckImpl(BottleneckKind kind, int64_t in, int64_t out, int64_t dilation, double dropout_p);
  // indices: set for a downsampling block (the max-pool argmax), untouched otherwise.
  torch::Tensor forward(const torch::Tensor& x, torch::Tensor* indices);
  void Fold();

 private:
  BottleneckKind kind_;
  int64_t in_;
  int64_t out_;
  ConvBn project_{nullptr};
  torch::nn::PReLU act1_{nullptr};
  torch::nn::Conv2d asym_first_{nullptr};  // 5x1, asymmetric only
  ConvBn main_{nullptr};
  torch::nn::PReLU act2_{nullptr};
  ConvBn expand_{nullptr};
  torch::nn::Dropout2d dropout_{nullptr};
  torch::nn::PReLU act_out_{nullptr};
};
TORCH_MODULE(Bottleneck);

// Upsampling bottleneck (stages 4 and 5): main branch 1x1 conv + BN then max-unpooling with the
// indices of the matching downsampling; extension 1x1 -> 3x3 transposed conv stride 2 -> 1x1.
class UpsamplingImpl : public torch::nn::Module {
 public:
  UpsamplingImpl(int64_t in, int64_t out, double dropout_p);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& indices,
                        const std::vector<int64_t>& output_hw);
  void Fold();

 private:
  ConvBn main_conv_{nullptr};
  ConvBn project_{nullptr};
  torch::nn::PReLU act1_{nullptr};
  ConvBn deconv_{nullptr};
  torch::nn::PReLU act2_{nullptr};
  ConvBn expand_{nullptr};
  torch::nn::Dropout2d dropout_{nullptr};
  torch::nn::PReLU act_out_{nullptr};
};
TORCH_MODULE(Upsampling);

struct EnetOptions {
  int64_t classes = 2;
  double dropout_stage1 = 0.01;
  double dropout_later = 0.1;
};

class EnetImpl : public torch::nn::Module {
 public:
  explicit EnetImpl(const EnetOptions& options = {});
  torch::Tensor forward(const torch::Tensor& x);
  // Folds every batch norm into its convolution (inference only; see ConvBn::Fold). The initial
  // block's pooled channels keep a per-channel scale and shift.
  void FoldBatchNorm();
  // Lays every 4-d weight out in `format` (ChannelsLast: NHWC); feed inputs in the same format.
  void ToMemoryFormat(torch::MemoryFormat format);
  int64_t classes() const { return options_.classes; }

 private:
  EnetOptions options_;
  // Initial block: 3x3 conv stride 2 (13 filters) concatenated with a 2x2 max-pool (3 channels),
  // batch norm and PReLU over the 16.
  torch::nn::Conv2d initial_conv_{nullptr};
  torch::nn::BatchNorm2d initial_bn_{nullptr};
  torch::nn::PReLU initial_act_{nullptr};
  bool initial_folded_ = false;
  torch::Tensor initial_conv_w_, initial_conv_b_, pool_scale_, pool_shift_;
  Bottleneck down1_{nullptr};
  torch::nn::ModuleList stage1_{nullptr};
  Bottleneck down2_{nullptr};
  torch::nn::ModuleList stage23_{nullptr};
  Upsampling up4_{nullptr};
  torch::nn::ModuleList stage4_{nullptr};
  Upsampling up5_{nullptr};
  torch::nn::ModuleList stage5_{nullptr};
  torch::nn::ConvTranspose2d full_conv_{nullptr};
};
TORCH_MODULE(Enet);

// Number of learnable parameters (weights, biases, BN affine, PReLU slopes; no running stats).
int64_t CountParameters(torch::nn::Module& module);

// ImageNet per-channel statistics (RGB); the network's input is (rgb / 255 - mean) / std.
inline constexpr float kRgbMean[3] = {0.485F, 0.456F, 0.406F};
inline constexpr float kRgbStd[3] = {0.229F, 0.224F, 0.225F};

// uint8 HWC RGB [h][w][3] -> float32 1 x 3 x h x w normalised (a new tensor; the input is copied).
torch::Tensor NormalizeRgb(const uint8_t* rgb, int64_t height, int64_t width);
// Same for a batch tensor uint8 N x H x W x 3 -> float N x 3 x H x W.
torch::Tensor NormalizeRgbBatch(const torch::Tensor& rgb_nhwc_u8);

}  // namespace autopilot::perception::enet
