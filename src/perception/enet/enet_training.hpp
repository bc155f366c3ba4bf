#pragma once
// The parts of ENet training that the training tool (tools/train_enet) and the tests share:
// label remapping, augmentation, batching, the Dice + cross-entropy loss, one optimiser step,
// road IoU counts, and saving / loading weights. No threads, no clock; file I/O only in
// SaveEnet / LoadEnet / LoadEnetRoadIndex.
//
// Images are OpenCV 8-bit RGB (CV_8UC3, row 0 at the top); labels CV_8UC1 training targets:
// 0 not road, 1 road (RemapRoadLabels) or the class indices themselves (RemapClassLabels), and
// kIgnoreLabel void (no loss, not counted).
//
// Thread safety: none of these functions keep state; a model or an optimiser must not be shared
// between threads.

#include <torch/torch.h>

#include <cstdint>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "enet_model.hpp"

namespace autopilot::perception::enet {

inline constexpr uint8_t kIgnoreLabel = 255;

// CamVid class index -> training target: road_class -> 1, void_class -> kIgnoreLabel, any other
// value -> 0. void_class < 0 disables the ignore class. In place.
void RemapRoadLabels(cv::Mat* labels, int road_class, int void_class);

// All classes as supervision (the ENet paper's training): a label below `classes` stays its own
// target, void_class and anything at or above `classes` -> kIgnoreLabel. In place.
void RemapClassLabels(cv::Mat* labels, int classes, int void_class);

// ENet's class weighting (Paszke et al. 2016, section 5.2): w_c = 1 / ln(c + p_c), p_c the
// class's share of the labelled (not ignored) pixels of `labels`, c = 1.02; a float tensor of
// `classes` weights (1 / ln(c) for a class never seen: the most weight, as for the rarest).
torch::Tensor EnetClassWeights(const std::vector<cv::Mat>& labels, int classes, double c = 1.02);

struct AugmentOptions {
  int out_width_px = 240;   // crop size, divisible by 8
  int out_height_px = 176;  // crop size, divisible by 8
  // The image is first resized so that it covers the crop exactly (scale 1) or is up to this
  // much larger (uniform in [min_scale, max_scale]), then cropped at a random place.
  double min_scale = 1.0;
  double max_scale = 2.0;
  double flip_probability = 0.5;    // horizontal flip
  double brightness_jitter = 0.25;  // multiplicative factor in [1 - j, 1 + j]
  double contrast_jitter = 0.25;    // around the image mean, factor in [1 - j, 1 + j]
  double saturation_jitter = 0.25;  // blend with grey, factor in [1 - j, 1 + j]
  // Stronger changes, each off at 0 (StrongAugmentOptions turns them on); a setting left at 0
  // draws nothing from the rng, so the crops above stay as they were.
  double max_rotation_deg = 0.0;  // roll of the camera, uniform in [-r, r]; void at the borders
  double gamma_jitter = 0.0;      // exposure curve: (x / 255)^g, log g uniform in +-ln(1 + j)
  double channel_gain_jitter = 0.0;  // white balance: each channel times [1 - j, 1 + j]
  double max_noise_stddev = 0.0;     // sensor noise: Gaussian, stddev uniform in [0, s] grey levels
  double blur_probability = 0.0;     // a defocus: Gaussian blur, sigma uniform in [0.5, 1.5] px
};

// The shipped recipe's augmentation (models/README.md): the above plus camera roll, exposure,
// white balance, noise and defocus, for drives under other light and other cameras.
AugmentOptions StrongAugmentOptions(int out_width_px, int out_height_px);

// One augmented crop (out_width_px x out_height_px). Labels are resized by nearest neighbour.
// Draws from rng in a fixed order, so a seeded rng gives the same crop.
void Augment(const cv::Mat& rgb, const cv::Mat& labels, const AugmentOptions& options,
             std::mt19937_64& rng, cv::Mat* out_rgb, cv::Mat* out_labels);

// Stacks equal-size images and labels: input float N x 3 x H x W normalised, target int64
// N x H x W.
struct Batch {
  torch::Tensor input;
  torch::Tensor target;
};
Batch MakeBatch(const std::vector<cv::Mat>& rgb, const std::vector<cv::Mat>& labels);

struct LossParts {
  torch::Tensor total;  // ce + dice
  torch::Tensor cross_entropy;
  torch::Tensor dice;  // 1 - soft Dice of the road class (road_index) over the labelled pixels
};
// logits N x C x H x W (C >= 2), target N x H x W int64 in {0..C-1, ignore}; the Dice term is
// the road class's (`road_index`); `class_weights` (C floats, or undefined: all 1) weigh the
// cross-entropy.
LossParts DiceCrossEntropyLoss(const torch::Tensor& logits, const torch::Tensor& target,
                               int64_t road_index = 1,
                               const torch::Tensor& class_weights = torch::Tensor());

// One Adam (or any optimiser) step on a batch; returns the loss parts (detached).
LossParts TrainStep(Enet& model, torch::optim::Optimizer& optimizer, const Batch& batch,
                    int64_t road_index = 1,
                    const torch::Tensor& class_weights = torch::Tensor());

struct RoadCounts {
  int64_t true_positive = 0;
  int64_t false_positive = 0;
  int64_t false_negative = 0;
  int64_t true_negative = 0;
  void Add(const RoadCounts& o);
  double Iou() const;        // tp / (tp + fp + fn); 0 when the union is empty
  double Precision() const;  // tp / (tp + fp); 0 when nothing is predicted
  double Recall() const;     // tp / (tp + fn); 0 when there is no road
};
// predicted_road and target: same shape; target pixels equal to kIgnoreLabel are skipped; road
// is the target value `road_index`.
RoadCounts CountRoad(const torch::Tensor& predicted_road, const torch::Tensor& target,
                     int64_t road_index = 1);

// Weights file: the module's parameters and buffers plus the class count ("enet_classes") and
// which output is road ("enet_road_index"; a file without it is a road / not-road network,
// road = 1).
void SaveEnet(Enet& model, const std::string& path, int64_t road_index = 1);
core::StatusOr<Enet> LoadEnet(const std::string& path);
core::StatusOr<int64_t> LoadEnetRoadIndex(const std::string& path);

}  // namespace autopilot::perception::enet
