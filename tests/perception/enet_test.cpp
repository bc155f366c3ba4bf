// ENet: the architecture against the paper's table (parameter count, output shapes), batch-norm
// folding and channels-last against the plain model, weights round trip, label remap, and a tiny
// training run that must reduce the loss.

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "enet_model.hpp"
#include "enet_training.hpp"

namespace autopilot::perception::enet {
namespace {

// Learnable parameters of each block, by hand from the paper's Table 1 and the reference code's
// choices (projection ratio 4 of the output channels, bias on the 3x3 / transposed convolutions
// and the initial conv, no bias on the 1x1 projections, BN affine 2 per channel, PReLU 1 per
// channel). i = internal channels.
int64_t Regular(int64_t c) {
  const int64_t i = c / 4;
  // 1x1 c->i, BN+PReLU(i), 3x3 i->i + bias, BN+PReLU(i), 1x1 i->c, BN(c), PReLU(c).
  return c * i + 3 * i + (9 * i * i + i) + 3 * i + i * c + 2 * c + c;
}
int64_t Asymmetric(int64_t c) {
  const int64_t i = c / 4;
  // 5x1 without bias then 1x5 with bias in place of the 3x3.
  return Regular(c) - (9 * i * i + i) + (5 * i * i) + (5 * i * i + i);
}
int64_t Downsampling(int64_t in, int64_t out) {
  const int64_t i = out / 4;
  // 2x2 stride-2 in->i, BN+PReLU(i), 3x3 + bias, BN+PReLU(i), 1x1 i->out, BN(out), PReLU(out).
  return 4 * in * i + 3 * i + (9 * i * i + i) + 3 * i + i * out + 2 * out + out;
}
int64_t Upsampling(int64_t in, int64_t out) {
  const int64_t i = out / 4;
  // Main 1x1 in->out + BN(out); extension 1x1 in->i, BN+PReLU, 3x3 transposed + bias, BN+PReLU,
  // 1x1 i->out, BN(out); PReLU(out).
  return in * out + 2 * out + in * i + 3 * i + (9 * i * i + i) + 3 * i + i * out + 2 * out + out;
}
int64_t ExpectedParameters(int64_t classes) {
  const int64_t initial = 13 * 3 * 9 + 13 + 2 * 16 + 16;
  const int64_t stage1 = Downsampling(16, 64) + 4 * Regular(64);
  // Stages 2 and 3: 6 regular/dilated and 2 asymmetric each, stage 2 after a downsampling.
  const int64_t stage23 = Downsampling(64, 128) + 2 * (6 * Regular(128) + 2 * Asymmetric(128));
  const int64_t stage4 = Upsampling(128, 64) + 2 * Regular(64);
  const int64_t stage5 = Upsampling(64, 16) + Regular(16);
  const int64_t full_conv = 16 * classes * 2 * 2 + classes;
  return initial + stage1 + stage23 + stage4 + stage5 + full_conv;
}

TEST(EnetTest, ParameterCountMatchesThePaperTable) {
  for (int64_t classes : {2, 12, 20}) {
    Enet model(EnetOptions{classes});
    // Exact: the count is arithmetic; any difference is a layer that is not the table's.
    EXPECT_EQ(CountParameters(*model), ExpectedParameters(classes)) << classes << " classes";
  }
  Enet road(EnetOptions{2});
  EXPECT_EQ(CountParameters(*road), 363542);
  // The paper quotes 0.37 M (Table 3; Cityscapes' classes); the count moves by 65 per class.
  EXPECT_GT(CountParameters(*road), 350000);
  EXPECT_LT(CountParameters(*road), 370000);
}

TEST(EnetTest, OutputShapeFollowsTheInput) {
  at::set_num_threads(1);
  torch::NoGradGuard no_grad;
  Enet model(EnetOptions{3});
  model->eval();
  for (auto [h, w] : {std::pair<int64_t, int64_t>{64, 64}, {48, 80}, {176, 240}, {24, 8}}) {
    const torch::Tensor y = model->forward(torch::randn({2, 3, h, w}));
    EXPECT_EQ(y.sizes(), (std::vector<int64_t>{2, 3, h, w})) << h << "x" << w;
  }
  EXPECT_THROW(model->forward(torch::randn({1, 3, 60, 64})), std::invalid_argument);
  EXPECT_THROW(model->forward(torch::randn({1, 1, 64, 64})), std::invalid_argument);
}

// A model whose batch norms have non-trivial running statistics and affine parameters.
Enet PerturbedModel(int64_t classes) {
  torch::manual_seed(3);
  Enet model(EnetOptions{classes});
  torch::NoGradGuard no_grad;
  for (auto& b : model->named_buffers()) {
    if (b.key().find("running_mean") != std::string::npos) b.value().uniform_(-0.3, 0.3);
    if (b.key().find("running_var") != std::string::npos) b.value().uniform_(0.5, 2.0);
  }
  for (auto& p : model->named_parameters()) {
    if (p.key().find("bn.weight") != std::string::npos ||
        p.key().find("initial_bn.weight") != std::string::npos) {
      p.value().uniform_(0.5, 1.5);
    }
    if (p.key().find("bn.bias") != std::string::npos) p.value().uniform_(-0.2, 0.2);
  }
  model->eval();
  return model;
}

TEST(EnetTest, FoldedBatchNormGivesTheSameLogits) {
  at::set_num_threads(1);
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({1, 3, 64, 96});
  Enet model = PerturbedModel(2);
  const torch::Tensor plain = model->forward(x);
  model->FoldBatchNorm();
  const torch::Tensor folded = model->forward(x);
  // float32 through ~30 layers: relative rounding ~1e-6 per op, logits O(1).
  const double scale = plain.abs().max().item<double>();
  EXPECT_GT(scale, 0.01);
  EXPECT_LT((plain - folded).abs().max().item<double>(), 1e-4 * std::max(1.0, scale));
  model->ToMemoryFormat(torch::MemoryFormat::ChannelsLast);
  const torch::Tensor nhwc = model->forward(x.contiguous(torch::MemoryFormat::ChannelsLast));
  EXPECT_LT((plain - nhwc).abs().max().item<double>(), 1e-4 * std::max(1.0, scale));
  // A folded model refuses to train rather than silently ignoring batch statistics.
  model->train();
  EXPECT_THROW(model->forward(x), std::logic_error);
}

TEST(EnetTest, WeightsRoundTrip) {
  at::set_num_threads(1);
  torch::NoGradGuard no_grad;
  Enet model = PerturbedModel(3);
  const std::string path =
      (std::filesystem::temp_directory_path() / "enet_test_roundtrip.pt").string();
  SaveEnet(model, path);
  auto loaded = LoadEnet(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded.value()->classes(), 3);
  const torch::Tensor x = torch::randn({1, 3, 32, 32});
  EXPECT_TRUE(torch::equal(model->forward(x), loaded.value()->forward(x)));
  std::filesystem::remove(path);

  EXPECT_FALSE(LoadEnet("/nonexistent/enet.pt").ok());
  const std::string junk = (std::filesystem::temp_directory_path() / "enet_test_junk.pt").string();
  std::FILE* f = std::fopen(junk.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  std::fputs("not a weights file", f);
  std::fclose(f);
  auto bad = LoadEnet(junk);
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), core::StatusCode::kInvalidArgument);
  std::filesystem::remove(junk);
}

TEST(EnetTest, RemapsCamvidLabels) {
  cv::Mat labels = (cv::Mat_<uint8_t>(1, 6) << 0, 3, 4, 11, 3, 8);
  RemapRoadLabels(&labels, 3, 11);
  const std::vector<uint8_t> want = {0, 1, 0, kIgnoreLabel, 1, 0};
  for (int c = 0; c < 6; ++c)
    EXPECT_EQ(labels.at<uint8_t>(0, c), want[static_cast<std::size_t>(c)]);
}

TEST(EnetTest, RemapsCamvidLabelsToTheirOwnClasses) {
  cv::Mat labels = (cv::Mat_<uint8_t>(1, 6) << 0, 3, 10, 11, 12, 8);
  RemapClassLabels(&labels, 11, 11);
  const std::vector<uint8_t> want = {0, 3, 10, kIgnoreLabel, kIgnoreLabel, 8};
  for (int c = 0; c < 6; ++c)
    EXPECT_EQ(labels.at<uint8_t>(0, c), want[static_cast<std::size_t>(c)]);
}

TEST(EnetTest, ClassWeightsAreEnetsInverseLogShare) {
  // 6 of 8 labelled pixels class 0, 2 class 1, none class 2; the void pixel does not count.
  const cv::Mat labels = (cv::Mat_<uint8_t>(1, 9) << 0, 0, 0, 0, 0, 0, 1, 1, kIgnoreLabel);
  const torch::Tensor w = EnetClassWeights({labels}, 3);
  ASSERT_EQ(w.numel(), 3);
  EXPECT_NEAR(w[0].item<double>(), 1.0 / std::log(1.02 + 0.75), 1e-5);
  EXPECT_NEAR(w[1].item<double>(), 1.0 / std::log(1.02 + 0.25), 1e-5);
  EXPECT_NEAR(w[2].item<double>(), 1.0 / std::log(1.02), 1e-4);  // unseen: the largest
  EXPECT_GT(w[2].item<double>(), w[1].item<double>());
  EXPECT_GT(w[1].item<double>(), w[0].item<double>());
}

TEST(EnetTest, TheRoadClassOfAManyClassModelIsScored) {
  // Three classes, road = 2: confident correct logits give ~0 loss and a perfect road count;
  // the road mask scored against class 1 instead matches none of it.
  const torch::Tensor target = torch::tensor({{{2, 0}, {1, 2}}}, torch::kLong);
  torch::Tensor logits = torch::zeros({1, 3, 2, 2});
  logits.index_put_({0, 2, 0, 0}, 20.0);
  logits.index_put_({0, 0, 0, 1}, 20.0);
  logits.index_put_({0, 1, 1, 0}, 20.0);
  logits.index_put_({0, 2, 1, 1}, 20.0);
  const torch::Tensor weights = torch::tensor({1.0F, 5.0F, 2.0F});
  const LossParts loss = DiceCrossEntropyLoss(logits, target, 2, weights);
  EXPECT_LT(loss.cross_entropy.item<double>(), 1e-6);
  EXPECT_LT(loss.dice.item<double>(), 1e-6);
  const RoadCounts road = CountRoad(logits.argmax(1).eq(2), target, 2);
  EXPECT_EQ(road.true_positive, 2);
  EXPECT_DOUBLE_EQ(road.Iou(), 1.0);
  EXPECT_DOUBLE_EQ(CountRoad(logits.argmax(1).eq(2), target, 1).Iou(), 0.0);
  // Weights change a wrong pixel's cost: all-equal logits cost ln 3 unweighted, and weighting
  // keeps that (a weighted mean of equal terms).
  const torch::Tensor flat = torch::zeros({1, 3, 2, 2});
  EXPECT_NEAR(DiceCrossEntropyLoss(flat, target, 2, weights).cross_entropy.item<double>(),
              std::log(3.0), 1e-5);
}

TEST(EnetTest, LossIgnoresVoidAndCountsRoad) {
  // Perfectly confident, correct logits on the non-void pixels: CE ~ 0 and Dice ~ 0 whatever
  // the void pixel's logits say.
  torch::Tensor target = torch::tensor({{{1, 0}, {255, 1}}}, torch::kLong);
  torch::Tensor logits = torch::zeros({1, 2, 2, 2});
  logits.index_put_({0, 1, 0, 0}, 20.0);
  logits.index_put_({0, 0, 0, 1}, 20.0);
  logits.index_put_({0, 0, 1, 0}, 20.0);  // void pixel, wrongly "not road": ignored
  logits.index_put_({0, 1, 1, 1}, 20.0);
  const LossParts loss = DiceCrossEntropyLoss(logits, target);
  EXPECT_LT(loss.cross_entropy.item<double>(), 1e-6);
  EXPECT_LT(loss.dice.item<double>(), 1e-6);
  const RoadCounts counts = CountRoad(logits.argmax(1).eq(1), target);
  EXPECT_EQ(counts.true_positive, 2);
  EXPECT_EQ(counts.false_positive, 0);
  EXPECT_EQ(counts.false_negative, 0);
  EXPECT_EQ(counts.true_negative, 1);
  EXPECT_DOUBLE_EQ(counts.Iou(), 1.0);
}

// Synthetic road scenes: grey road trapezoid at the bottom, green/brown verge, blue sky, noise.
void SyntheticScene(std::mt19937_64& rng, int w, int h, cv::Mat* rgb, cv::Mat* labels) {
  std::uniform_int_distribution<int> shift(-w / 6, w / 6);
  *rgb = cv::Mat(h, w, CV_8UC3, cv::Scalar(70, 110, 40));
  *labels = cv::Mat(h, w, CV_8UC1, cv::Scalar(0));
  const int horizon = h / 3 + shift(rng) / 4;
  cv::rectangle(*rgb, {0, 0, w, horizon}, cv::Scalar(120, 160, 220), cv::FILLED);
  const int cx = w / 2 + shift(rng);
  const std::vector<cv::Point> road = {
      {cx - w / 12, horizon}, {cx + w / 12, horizon}, {w - 1, h - 1}, {0, h - 1}};
  cv::fillConvexPoly(*rgb, road, cv::Scalar(110, 110, 110));
  cv::fillConvexPoly(*labels, road, cv::Scalar(3));
  cv::Mat n(h, w, CV_16SC3);
  cv::randn(n, 0, 12);
  cv::Mat f;
  rgb->convertTo(f, CV_16SC3);
  f += n;
  f.convertTo(*rgb, CV_8UC3);
}

TEST(EnetTest, TinyTrainingRunReducesTheLoss) {
  // One thread: CI runs tests side by side on 2 cores, where a 2-thread OpenMP team waits on
  // its descheduled partner at every op.
  at::set_num_threads(1);
  torch::manual_seed(7);
  std::mt19937_64 rng(7);
  constexpr int kW = 64;
  constexpr int kH = 48;
  std::vector<cv::Mat> images(4);
  std::vector<cv::Mat> labels(4);
  for (std::size_t i = 0; i < images.size(); ++i) {
    SyntheticScene(rng, 96, 72, &images[i], &labels[i]);
    RemapRoadLabels(&labels[i], 3, 11);
  }
  AugmentOptions aug;
  aug.out_width_px = kW;
  aug.out_height_px = kH;
  Enet model(EnetOptions{2});
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(5e-3));

  auto batch_at = [&](std::mt19937_64& r) {
    std::vector<cv::Mat> bi(images.size());
    std::vector<cv::Mat> bl(images.size());
    for (std::size_t i = 0; i < images.size(); ++i) {
      Augment(images[i], labels[i], aug, r, &bi[i], &bl[i]);
    }
    return MakeBatch(bi, bl);
  };
  // Loss on a fixed evaluation batch, in eval mode (running statistics, no dropout).
  std::mt19937_64 eval_rng(99);
  const Batch eval_batch = batch_at(eval_rng);
  auto eval_loss = [&] {
    torch::NoGradGuard no_grad;
    model->eval();
    return DiceCrossEntropyLoss(model->forward(eval_batch.input), eval_batch.target)
        .total.item<double>();
  };
  double first_train = 0.0;
  double last_train = 0.0;
  for (int step = 0; step < 40; ++step) {
    const LossParts loss = TrainStep(model, adam, batch_at(rng));
    if (step == 0) first_train = loss.total.item<double>();
    last_train = loss.total.item<double>();
  }
  const double final_eval = eval_loss();
  EXPECT_LT(last_train, 0.6 * first_train) << "first " << first_train << " last " << last_train;
  EXPECT_LT(final_eval, first_train);
  torch::NoGradGuard no_grad;
  const RoadCounts counts =
      CountRoad(model->forward(eval_batch.input).argmax(1).eq(1), eval_batch.target);
  EXPECT_GT(counts.Iou(), 0.6);
}

TEST(EnetTest, AugmentIsDeterministicForASeed) {
  std::mt19937_64 scene_rng(1);
  cv::Mat rgb;
  cv::Mat lab;
  SyntheticScene(scene_rng, 120, 90, &rgb, &lab);
  AugmentOptions aug;
  aug.out_width_px = 64;
  aug.out_height_px = 48;
  cv::Mat a_img, a_lab, b_img, b_lab;
  std::mt19937_64 r1(5);
  std::mt19937_64 r2(5);
  Augment(rgb, lab, aug, r1, &a_img, &a_lab);
  Augment(rgb, lab, aug, r2, &b_img, &b_lab);
  ASSERT_EQ(a_img.size(), cv::Size(64, 48));
  EXPECT_EQ(cv::norm(a_img, b_img, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a_lab, b_lab, cv::NORM_INF), 0.0);
  // Labels stay labels: nearest-neighbour resizing creates no new values.
  for (int r = 0; r < a_lab.rows; ++r) {
    for (int c = 0; c < a_lab.cols; ++c) {
      const int v = a_lab.at<uint8_t>(r, c);
      EXPECT_TRUE(v == 0 || v == 3) << v;
    }
  }
}

// The strong recipe is as repeatable and keeps labels labels: the corners a roll brings in are
// void (no loss), never a class.
TEST(EnetTest, StrongAugmentIsDeterministicAndVoidsTheRolledInCorners) {
  std::mt19937_64 scene_rng(1);
  cv::Mat rgb;
  cv::Mat lab;
  SyntheticScene(scene_rng, 120, 90, &rgb, &lab);
  AugmentOptions strong = StrongAugmentOptions(64, 48);
  strong.max_rotation_deg = 20.0;  // a roll whose corners must show at this crop
  strong.min_scale = strong.max_scale = 1.0;
  cv::Mat a_img, a_lab, b_img, b_lab;
  int void_crops = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    std::mt19937_64 r1(seed);
    std::mt19937_64 r2(seed);
    Augment(rgb, lab, strong, r1, &a_img, &a_lab);
    Augment(rgb, lab, strong, r2, &b_img, &b_lab);
    ASSERT_EQ(a_img.size(), cv::Size(64, 48));
    ASSERT_EQ(a_lab.size(), cv::Size(64, 48));
    EXPECT_EQ(cv::norm(a_img, b_img, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(a_lab, b_lab, cv::NORM_INF), 0.0);
    bool any_void = false;
    for (int r = 0; r < a_lab.rows; ++r) {
      for (int c = 0; c < a_lab.cols; ++c) {
        const int v = a_lab.at<uint8_t>(r, c);
        EXPECT_TRUE(v == 0 || v == 3 || v == kIgnoreLabel) << v;
        any_void = any_void || v == kIgnoreLabel;
      }
    }
    void_crops += any_void ? 1 : 0;
  }
  EXPECT_GE(void_crops, 6);  // a roll of up to 20 degrees over the whole frame
}

}  // namespace
}  // namespace autopilot::perception::enet
