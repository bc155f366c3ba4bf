#include "enet_model.hpp"

#include <stdexcept>
#include <string>

namespace autopilot::perception::enet {
namespace {

torch::nn::PReLU MakePrelu(int64_t channels) {
  return torch::nn::PReLU(torch::nn::PReLUOptions().num_parameters(channels).init(0.25));
}

torch::nn::Dropout2d MakeDropout(double p) {
  return torch::nn::Dropout2d(torch::nn::Dropout2dOptions(p));
}

}  // namespace

ConvBnImpl::ConvBnImpl(const ConvBnOptions& options) : options_(options) {
  if (options.transposed) {
    std::vector<int64_t> output_padding;
    for (int64_t s : options.stride) output_padding.push_back(s - 1);
    deconv_ = register_module(
        "deconv", torch::nn::ConvTranspose2d(
                      torch::nn::ConvTranspose2dOptions(options.in, options.out, options.kernel)
                          .stride(options.stride)
                          .padding(options.padding)
                          .output_padding(output_padding)
                          .bias(options.bias)));
  } else {
    conv_ = register_module(
        "conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(options.in, options.out, options.kernel)
                                      .stride(options.stride)
                                      .padding(options.padding)
                                      .dilation(options.dilation)
                                      .bias(options.bias)));
  }
  bn_ = register_module(
      "bn", torch::nn::BatchNorm2d(torch::nn::BatchNormOptions(options.out).eps(kBatchNormEps)));
}

torch::Tensor ConvBnImpl::forward(const torch::Tensor& x) {
  if (!folded_) {
    return bn_->forward(options_.transposed ? deconv_->forward(x) : conv_->forward(x));
  }
  if (is_training()) throw std::logic_error("ConvBn: a folded module cannot train");
  if (options_.transposed) {
    return torch::conv_transpose2d(x, folded_weight_, folded_bias_, options_.stride,
                                   options_.padding, deconv_->options.output_padding());
  }
  return torch::conv2d(x, folded_weight_, folded_bias_, options_.stride, options_.padding,
                       options_.dilation);
}

void ConvBnImpl::Fold() {
  if (folded_) return;
  torch::NoGradGuard no_grad;
  const torch::Tensor scale = bn_->weight / torch::sqrt(bn_->running_var + kBatchNormEps);
  const torch::Tensor& w = options_.transposed ? deconv_->weight : conv_->weight;
  const torch::Tensor bias_in = options_.bias
                                    ? (options_.transposed ? deconv_->bias : conv_->bias).clone()
                                    : torch::zeros({options_.out}, w.options());
  // Conv2d weights are [out][in][kh][kw]; ConvTranspose2d weights are [in][out][kh][kw].
  folded_weight_ = options_.transposed ? (w * scale.view({1, -1, 1, 1})).contiguous()
                                       : (w * scale.view({-1, 1, 1, 1})).contiguous();
  folded_bias_ = ((bias_in - bn_->running_mean) * scale + bn_->bias).contiguous();
  folded_ = true;
}

void ConvBnImpl::ToMemoryFormat(torch::MemoryFormat format) {
  if (folded_) folded_weight_ = folded_weight_.contiguous(format);
}

BottleneckImpl::BottleneckImpl(BottleneckKind kind, int64_t in, int64_t out, int64_t dilation,
                               double dropout_p)
    : kind_(kind), in_(in), out_(out) {
  const int64_t internal = out / 4;
  const bool down = kind == BottleneckKind::kDownsampling;
  if (!down && in != out) throw std::invalid_argument("Bottleneck: in != out without downsampling");
  ConvBnOptions project;
  project.in = in;
  project.out = internal;
  project.kernel = down ? std::vector<int64_t>{2, 2} : std::vector<int64_t>{1, 1};
  project.stride = down ? std::vector<int64_t>{2, 2} : std::vector<int64_t>{1, 1};
  project_ = register_module("project", ConvBn(project));
  act1_ = register_module("act1", MakePrelu(internal));

  ConvBnOptions main;
  main.in = internal;
  main.out = internal;
  main.bias = true;
  if (kind == BottleneckKind::kAsymmetric) {
    // 5x1 then 1x5 (the paper's "asymmetric 5"): the first without bias, as the reference code.
    asym_first_ = register_module(
        "asym_first",
        torch::nn::Conv2d(
            torch::nn::Conv2dOptions(internal, internal, {5, 1}).padding({2, 0}).bias(false)));
    main.kernel = {1, 5};
    main.padding = {0, 2};
  } else {
    const int64_t d = kind == BottleneckKind::kDilated ? dilation : 1;
    main.kernel = {3, 3};
    main.padding = {d, d};
    main.dilation = {d, d};
  }
  main_ = register_module("main", ConvBn(main));
  act2_ = register_module("act2", MakePrelu(internal));

  ConvBnOptions expand;
  expand.in = internal;
  expand.out = out;
  expand.kernel = {1, 1};
  expand_ = register_module("expand", ConvBn(expand));
  dropout_ = register_module("dropout", MakeDropout(dropout_p));
  act_out_ = register_module("act_out", MakePrelu(out));
}

torch::Tensor BottleneckImpl::forward(const torch::Tensor& x, torch::Tensor* indices) {
  torch::Tensor ext = act1_->forward(project_->forward(x));
  if (asym_first_) ext = asym_first_->forward(ext);
  ext = act2_->forward(main_->forward(ext));
  ext = dropout_->forward(expand_->forward(ext));
  torch::Tensor skip = x;
  if (kind_ == BottleneckKind::kDownsampling) {
    auto [pooled, argmax] = torch::max_pool2d_with_indices(x, {2, 2}, {2, 2});
    if (indices != nullptr) *indices = argmax;
    // Zero-pad the channels from in_ to out_ (pad takes the last dims first: W, H, C).
    skip = torch::constant_pad_nd(pooled, {0, 0, 0, 0, 0, out_ - in_}, 0.0);
  }
  return act_out_->forward(skip + ext);
}

void BottleneckImpl::Fold() {
  project_->Fold();
  main_->Fold();
  expand_->Fold();
}

UpsamplingImpl::UpsamplingImpl(int64_t in, int64_t out, double dropout_p) {
  const int64_t internal = out / 4;
  ConvBnOptions main_conv;
  main_conv.in = in;
  main_conv.out = out;
  main_conv.kernel = {1, 1};
  main_conv_ = register_module("main_conv", ConvBn(main_conv));
  ConvBnOptions project;
  project.in = in;
  project.out = internal;
  project.kernel = {1, 1};
  project_ = register_module("project", ConvBn(project));
  act1_ = register_module("act1", MakePrelu(internal));
  ConvBnOptions deconv;
  deconv.in = internal;
  deconv.out = internal;
  deconv.kernel = {3, 3};
  deconv.stride = {2, 2};
  deconv.padding = {1, 1};
  deconv.bias = true;
  deconv.transposed = true;
  deconv_ = register_module("deconv", ConvBn(deconv));
  act2_ = register_module("act2", MakePrelu(internal));
  ConvBnOptions expand;
  expand.in = internal;
  expand.out = out;
  expand.kernel = {1, 1};
  expand_ = register_module("expand", ConvBn(expand));
  dropout_ = register_module("dropout", MakeDropout(dropout_p));
  act_out_ = register_module("act_out", MakePrelu(out));
}

torch::Tensor UpsamplingImpl::forward(const torch::Tensor& x, const torch::Tensor& indices,
                                      const std::vector<int64_t>& output_hw) {
  const torch::Tensor skip = torch::max_unpool2d(main_conv_->forward(x), indices, output_hw);
  torch::Tensor ext = act1_->forward(project_->forward(x));
  ext = act2_->forward(deconv_->forward(ext));
  ext = dropout_->forward(expand_->forward(ext));
  return act_out_->forward(skip + ext);
}

void UpsamplingImpl::Fold() {
  main_conv_->Fold();
  project_->Fold();
  deconv_->Fold();
  expand_->Fold();
}

EnetImpl::EnetImpl(const EnetOptions& options) : options_(options) {
  if (options.classes < 1) throw std::invalid_argument("Enet: classes must be >= 1");
  initial_conv_ = register_module(
      "initial_conv",
      torch::nn::Conv2d(torch::nn::Conv2dOptions(3, 13, 3).stride(2).padding(1).bias(true)));
  initial_bn_ = register_module(
      "initial_bn", torch::nn::BatchNorm2d(torch::nn::BatchNormOptions(16).eps(kBatchNormEps)));
  initial_act_ = register_module("initial_act", MakePrelu(16));

  const double p1 = options.dropout_stage1;
  const double p2 = options.dropout_later;
  down1_ = register_module("down1", Bottleneck(BottleneckKind::kDownsampling, 16, 64, 1, p1));
  stage1_ = register_module("stage1", torch::nn::ModuleList());
  for (int i = 0; i < 4; ++i)
    stage1_->push_back(Bottleneck(BottleneckKind::kRegular, 64, 64, 1, p1));

  down2_ = register_module("down2", Bottleneck(BottleneckKind::kDownsampling, 64, 128, 1, p2));
  stage23_ = register_module("stage23", torch::nn::ModuleList());
  // Table 1, bottlenecks x.1 .. x.8 of stages 2 and 3.
  const struct {
    BottleneckKind kind;
    int64_t dilation;
  } kStage[] = {{BottleneckKind::kRegular, 1},    {BottleneckKind::kDilated, 2},
                {BottleneckKind::kAsymmetric, 1}, {BottleneckKind::kDilated, 4},
                {BottleneckKind::kRegular, 1},    {BottleneckKind::kDilated, 8},
                {BottleneckKind::kAsymmetric, 1}, {BottleneckKind::kDilated, 16}};
  for (int stage = 0; stage < 2; ++stage) {
    for (const auto& b : kStage) {
      stage23_->push_back(Bottleneck(b.kind, 128, 128, b.dilation, p2));
    }
  }
  up4_ = register_module("up4", Upsampling(128, 64, p2));
  stage4_ = register_module("stage4", torch::nn::ModuleList());
  for (int i = 0; i < 2; ++i)
    stage4_->push_back(Bottleneck(BottleneckKind::kRegular, 64, 64, 1, p2));
  up5_ = register_module("up5", Upsampling(64, 16, p2));
  stage5_ = register_module("stage5", torch::nn::ModuleList());
  stage5_->push_back(Bottleneck(BottleneckKind::kRegular, 16, 16, 1, p2));
  full_conv_ = register_module(
      "full_conv", torch::nn::ConvTranspose2d(
                       torch::nn::ConvTranspose2dOptions(16, options.classes, 2).stride(2)));
}

torch::Tensor EnetImpl::forward(const torch::Tensor& x) {
  if (x.dim() != 4 || x.size(1) != 3 || x.size(2) % kSizeMultiple != 0 ||
      x.size(3) % kSizeMultiple != 0) {
    throw std::invalid_argument(
        "Enet: input must be N x 3 x H x W with H and W divisible by 8, got " +
        c10::str(x.sizes()));
  }
  torch::Tensor pooled = torch::max_pool2d(x, {2, 2}, {2, 2});
  torch::Tensor y;
  if (initial_folded_) {
    const torch::Tensor conv = torch::conv2d(x, initial_conv_w_, initial_conv_b_, 2, 1);
    pooled = pooled * pool_scale_ + pool_shift_;
    y = initial_act_->forward(torch::cat({conv, pooled}, 1));
  } else {
    y = initial_act_->forward(
        initial_bn_->forward(torch::cat({initial_conv_->forward(x), pooled}, 1)));
  }
  const std::vector<int64_t> hw1 = {y.size(2), y.size(3)};
  torch::Tensor indices1;
  y = down1_->forward(y, &indices1);
  for (auto& m : *stage1_) y = m->as<BottleneckImpl>()->forward(y, nullptr);
  const std::vector<int64_t> hw2 = {y.size(2), y.size(3)};
  torch::Tensor indices2;
  y = down2_->forward(y, &indices2);
  for (auto& m : *stage23_) y = m->as<BottleneckImpl>()->forward(y, nullptr);
  y = up4_->forward(y, indices2, hw2);
  for (auto& m : *stage4_) y = m->as<BottleneckImpl>()->forward(y, nullptr);
  y = up5_->forward(y, indices1, hw1);
  for (auto& m : *stage5_) y = m->as<BottleneckImpl>()->forward(y, nullptr);
  return full_conv_->forward(y);
}

void EnetImpl::FoldBatchNorm() {
  if (!initial_folded_) {
    torch::NoGradGuard no_grad;
    const torch::Tensor scale =
        initial_bn_->weight / torch::sqrt(initial_bn_->running_var + kBatchNormEps);
    const torch::Tensor shift = initial_bn_->bias - initial_bn_->running_mean * scale;
    const torch::Tensor conv_scale = scale.slice(0, 0, 13);
    initial_conv_w_ = (initial_conv_->weight * conv_scale.view({-1, 1, 1, 1})).contiguous();
    initial_conv_b_ = (initial_conv_->bias * conv_scale + shift.slice(0, 0, 13)).contiguous();
    pool_scale_ = scale.slice(0, 13, 16).view({1, 3, 1, 1}).contiguous();
    pool_shift_ = shift.slice(0, 13, 16).view({1, 3, 1, 1}).contiguous();
    initial_folded_ = true;
  }
  down1_->Fold();
  for (auto& m : *stage1_) m->as<BottleneckImpl>()->Fold();
  down2_->Fold();
  for (auto& m : *stage23_) m->as<BottleneckImpl>()->Fold();
  up4_->Fold();
  for (auto& m : *stage4_) m->as<BottleneckImpl>()->Fold();
  up5_->Fold();
  for (auto& m : *stage5_) m->as<BottleneckImpl>()->Fold();
}

void EnetImpl::ToMemoryFormat(torch::MemoryFormat format) {
  torch::NoGradGuard no_grad;
  for (auto& p : parameters()) {
    if (p.dim() == 4) p.set_data(p.contiguous(format));
  }
  if (initial_folded_) initial_conv_w_ = initial_conv_w_.contiguous(format);
  for (const auto& m : modules(/*include_self=*/false)) {
    if (auto* c = m->as<ConvBnImpl>()) c->ToMemoryFormat(format);
  }
}

int64_t CountParameters(torch::nn::Module& module) {
  int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

torch::Tensor NormalizeRgbBatch(const torch::Tensor& rgb_nhwc_u8) {
  const torch::Tensor mean =
      torch::tensor({kRgbMean[0], kRgbMean[1], kRgbMean[2]}).view({1, 3, 1, 1});
  const torch::Tensor inv_std =
      (1.0F / torch::tensor({kRgbStd[0], kRgbStd[1], kRgbStd[2]})).view({1, 3, 1, 1});
  return ((rgb_nhwc_u8.permute({0, 3, 1, 2}).to(torch::kFloat) / 255.0F - mean) * inv_std)
      .contiguous();
}

torch::Tensor NormalizeRgb(const uint8_t* rgb, int64_t height, int64_t width) {
  const torch::Tensor wrapped =
      torch::from_blob(const_cast<uint8_t*>(rgb), {1, height, width, 3}, torch::kUInt8);
  return NormalizeRgbBatch(wrapped);
}

}  // namespace autopilot::perception::enet
