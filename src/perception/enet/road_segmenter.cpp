#include "autopilot/perception/road_segmenter.hpp"

#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>

#include <algorithm>
#include <exception>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

#include "autopilot/perception/road_mask.hpp"
#include "enet_model.hpp"
#include "enet_training.hpp"

namespace autopilot::perception {

struct RoadSegmenter::Impl {
  enet::Enet model{nullptr};
  RoadMask road_mask;
};

core::Status RoadSegmenter::Options::Validate() const {
  auto bad = [](const std::string& what) {
    return core::InvalidArgumentError("perception::RoadSegmenter::Options: " + what);
  };
  if (model_path.empty()) return bad("model_path is empty");
  for (int side : {input_width_px, input_height_px}) {
    if (side < 8 || side > 4096 || side % 8 != 0) {
      return bad("input size " + std::to_string(input_width_px) + "x" +
                 std::to_string(input_height_px) + " must be in [8, 4096] and divisible by 8");
    }
  }
  if (road_class_index < -1) return bad("road_class_index must be -1 (the file's) or a class");
  if (!(road_probability_threshold >= 0.0F && road_probability_threshold <= 1.0F)) {
    return bad("road_probability_threshold must be in [0, 1]");
  }
  if (intra_op_threads < 1 || intra_op_threads > 64) {
    return bad("intra_op_threads must be in [1, 64]");
  }
  if (!(min_texture >= 0.0F && min_texture <= 255.0F)) return bad("min_texture must be in [0, 255]");
  if (!(max_clipped_fraction >= 0.0F && max_clipped_fraction <= 1.0F)) {
    return bad("max_clipped_fraction must be in [0, 1]");
  }
  return core::Status::Ok();
}

core::StatusOr<RoadSegmenter> RoadSegmenter::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  auto model = enet::LoadEnet(options.model_path);
  if (!model.ok()) return model.status();
  int road_class_index = options.road_class_index;
  if (road_class_index < 0) {
    auto from_file = enet::LoadEnetRoadIndex(options.model_path);
    if (!from_file.ok()) return from_file.status();
    road_class_index = static_cast<int>(from_file.value());
  }
  if (road_class_index >= model.value()->classes()) {
    return core::InvalidArgumentError(
        "road_class_index " + std::to_string(road_class_index) + " but '" +
        options.model_path + "' has " + std::to_string(model.value()->classes()) + " classes");
  }
  RoadMask::Options mask_options;
  mask_options.road_class_indices = {road_class_index};
  mask_options.road_probability_threshold = options.road_probability_threshold;
  mask_options.intra_op_threads = options.intra_op_threads;
  auto road_mask = RoadMask::Create(mask_options);
  if (!road_mask.ok()) return road_mask.status();
  try {
    enet::Enet net = std::move(model).value();
    net->eval();
    if (options.fold_batch_norm) net->FoldBatchNorm();
    if (options.channels_last) net->ToMemoryFormat(torch::MemoryFormat::ChannelsLast);
    auto impl = std::make_unique<Impl>(Impl{net, std::move(road_mask).value()});
    Options resolved = options;
    resolved.road_class_index = road_class_index;
    RoadSegmenter segmenter(resolved, std::move(impl));
    // One frame before the first real one: libtorch's first forward pass allocates its buffers
    // and picks its kernels (here ~2x a later pass), which would land on the first camera frame
    // of a run as a budget overrun.
    const std::vector<uint8_t> grey(
        static_cast<std::size_t>(options.input_width_px) *
            static_cast<std::size_t>(options.input_height_px) * 3U,
        128);
    (void)segmenter.Segment({options.input_width_px, options.input_height_px, grey, 0});
    return segmenter;
  } catch (const std::exception& e) {
    return core::InternalError(std::string("RoadSegmenter: preparing the model: ") + e.what());
  }
}

RoadSegmenter::RoadSegmenter(const Options& options, std::unique_ptr<Impl> impl)
    : options_(options), impl_(std::move(impl)) {}
RoadSegmenter::RoadSegmenter(RoadSegmenter&&) noexcept = default;
RoadSegmenter& RoadSegmenter::operator=(RoadSegmenter&&) noexcept = default;
RoadSegmenter::~RoadSegmenter() = default;

int RoadSegmenter::classes() const { return static_cast<int>(impl_->model->classes()); }

namespace {

struct FrameLook {
  float clipped_fraction = 0.0F;
  float texture = 0.0F;
};

// RoadSegmentation::clipped_fraction and texture of an RGB frame.
FrameLook Look(const cv::Mat& rgb) {
  cv::Mat grey;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  FrameLook look;
  const cv::Mat lower = grey.rowRange(grey.rows / 2, grey.rows);
  // A pixel is clipped when its brightest channel is at either end of the sensor's range.
  std::vector<cv::Mat> channels;
  cv::split(rgb.rowRange(rgb.rows / 2, rgb.rows), channels);
  cv::Mat brightest = cv::max(channels[0], cv::max(channels[1], channels[2]));
  const cv::Mat clipped = (brightest <= 8) | (brightest >= 250);
  look.clipped_fraction = static_cast<float>(cv::countNonZero(clipped)) /
                          static_cast<float>(std::max<int>(1, static_cast<int>(lower.total())));
  if (lower.rows < 2 || lower.cols < 2) return look;
  cv::Mat f;
  lower.convertTo(f, CV_32F);
  const double dx = cv::mean(cv::abs(f.colRange(1, f.cols) - f.colRange(0, f.cols - 1)))[0];
  const double dy = cv::mean(cv::abs(f.rowRange(1, f.rows) - f.rowRange(0, f.rows - 1)))[0];
  look.texture = static_cast<float>(std::min(dx, dy));
  return look;
}

}  // namespace

core::StatusOr<RoadSegmentation> RoadSegmenter::Segment(const RgbImageView& frame) {
  if (frame.width < 1 || frame.height < 1 || frame.width > 16384 || frame.height > 16384) {
    return core::InvalidArgumentError("RoadSegmenter: frame size " + std::to_string(frame.width) +
                                      "x" + std::to_string(frame.height) + " is not usable");
  }
  const std::size_t expected =
      static_cast<std::size_t>(frame.width) * static_cast<std::size_t>(frame.height) * 3;
  if (frame.rgb.size() != expected) {
    return core::InvalidArgumentError(
        "RoadSegmenter: frame buffer has " + std::to_string(frame.rgb.size()) + " bytes, " +
        std::to_string(frame.width) + "x" + std::to_string(frame.height) + " RGB needs " +
        std::to_string(expected));
  }
  try {
    if (at::get_num_threads() != options_.intra_op_threads) {
      at::set_num_threads(options_.intra_op_threads);
    }
    c10::InferenceMode inference_mode;
    const cv::Mat in(frame.height, frame.width, CV_8UC3, const_cast<uint8_t*>(frame.rgb.data()));
    cv::Mat resized;
    const cv::Size net_size(options_.input_width_px, options_.input_height_px);
    if (in.size() == net_size) {
      resized = in;
    } else {
      const bool shrink = net_size.width < in.cols && net_size.height < in.rows;
      cv::resize(in, resized, net_size, 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
    }
    const FrameLook look = Look(resized);
    torch::Tensor x = enet::NormalizeRgb(resized.ptr<uint8_t>(), resized.rows, resized.cols);
    if (options_.channels_last) x = x.contiguous(torch::MemoryFormat::ChannelsLast);
    const torch::Tensor logits = impl_->model->forward(x).contiguous();
    const LogitsShape shape{static_cast<int>(logits.size(1)), static_cast<int>(logits.size(2)),
                            static_cast<int>(logits.size(3))};
    const std::span<const float> values(logits.data_ptr<float>(),
                                        static_cast<std::size_t>(logits.numel()));
    auto mask = impl_->road_mask.Compute(values, shape, frame.width, frame.height);
    if (!mask.ok()) return mask.status();
    RoadSegmentation out;
    out.sample_time_us = frame.sample_time_us;
    out.width = frame.width;
    out.height = frame.height;
    out.mask = std::move(mask.value().mask);
    out.road_probability = std::move(mask.value().road_probability);
    out.mean_road_confidence = mask.value().mean_road_confidence;
    out.road_pixel_count = mask.value().road_pixel_count;
    out.certainty = mask.value().certainty;
    out.clipped_fraction = look.clipped_fraction;
    out.texture = look.texture;
    out.usable = look.texture >= options_.min_texture &&
                 look.clipped_fraction <= options_.max_clipped_fraction;
    return out;
  } catch (const std::exception& e) {
    return core::InternalError(std::string("RoadSegmenter: inference failed: ") + e.what());
  }
}

}  // namespace autopilot::perception
