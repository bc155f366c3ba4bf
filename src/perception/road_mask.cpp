#include "autopilot/perception/road_mask.hpp"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace autopilot::perception {
namespace {

std::string ShapeString(const LogitsShape& s) {
  return std::to_string(s.classes) + "x" + std::to_string(s.height) + "x" + std::to_string(s.width);
}

// at::set_num_threads stores a process-wide default and sets the calling thread's OpenMP team
// size; other threads pick the default up only on their first parallel op. It also clears
// oneDNN's primitive cache, so it is called only when the calling thread's count differs.
void SetIntraOpThreads(int threads) {
  if (at::get_num_threads() != threads) at::set_num_threads(threads);
}

}  // namespace

core::Status RoadMask::Options::Validate() const {
  auto bad = [](const std::string& what) {
    return core::InvalidArgumentError("perception::RoadMask::Options: " + what);
  };
  if (road_class_indices.empty()) return bad("road_class_indices is empty");
  for (std::size_t i = 0; i < road_class_indices.size(); ++i) {
    if (road_class_indices[i] < 0) return bad("road_class_indices has a negative index");
    for (std::size_t j = 0; j < i; ++j) {
      if (road_class_indices[i] == road_class_indices[j]) {
        return bad("road_class_indices repeats " + std::to_string(road_class_indices[i]));
      }
    }
  }
  if (!(road_probability_threshold >= 0.0F && road_probability_threshold <= 1.0F)) {
    return bad("road_probability_threshold must be in [0, 1]");
  }
  if (intra_op_threads < 1 || intra_op_threads > 64) {
    return bad("intra_op_threads must be in [1, 64]");
  }
  if (max_output_side_px < 1 || max_output_side_px > 16384) {
    return bad("max_output_side_px must be in [1, 16384]");
  }
  return core::Status::Ok();
}

core::StatusOr<RoadMask> RoadMask::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return RoadMask(options);
}

core::StatusOr<RoadMaskResult> RoadMask::Compute(std::span<const float> logits,
                                                 const LogitsShape& shape, int output_width,
                                                 int output_height) const {
  if (shape.classes < 1 || shape.height < 1 || shape.width < 1) {
    return core::InvalidArgumentError("logits shape " + ShapeString(shape) + " is not positive");
  }
  for (int c : options_.road_class_indices) {
    if (c >= shape.classes) {
      return core::InvalidArgumentError("road class " + std::to_string(c) + " is not among the " +
                                        std::to_string(shape.classes) + " classes of the logits");
    }
  }
  const int64_t expected_size =
      int64_t{shape.classes} * int64_t{shape.height} * int64_t{shape.width};
  if (static_cast<int64_t>(logits.size()) != expected_size) {
    return core::InvalidArgumentError("logits buffer has " + std::to_string(logits.size()) +
                                      " floats, shape " + ShapeString(shape) + " needs " +
                                      std::to_string(expected_size));
  }
  const int max_side = options_.max_output_side_px;
  if (output_width < 1 || output_height < 1 || output_width > max_side ||
      output_height > max_side) {
    return core::InvalidArgumentError("output size " + std::to_string(output_width) + "x" +
                                      std::to_string(output_height) + " is outside [1, " +
                                      std::to_string(max_side) + "]");
  }

  RoadMaskResult result;
  result.width = output_width;
  result.height = output_height;
  const auto out_pixels =
      static_cast<std::size_t>(output_width) * static_cast<std::size_t>(output_height);
  result.mask.resize(out_pixels);
  result.road_probability.resize(out_pixels);
  try {
    SetIntraOpThreads(options_.intra_op_threads);
    c10::InferenceMode inference_mode;
    // from_blob wraps the caller's buffer without a copy; nothing below writes to it.
    const at::Tensor x = at::from_blob(const_cast<float*>(logits.data()),
                                       {shape.classes, shape.height, shape.width}, at::kFloat);
    std::vector<int64_t> road_classes(options_.road_class_indices.begin(),
                                      options_.road_class_indices.end());
    const at::Tensor road_index = at::tensor(road_classes, at::kLong);
    // softmax subtracts the per-pixel max, so large logits do not overflow; an inf logit gives
    // NaN, mapped to 0. The clamp below removes rounding above 1 from summing classes.
    const at::Tensor p = at::nan_to_num(at::softmax(x, 0), 0.0, 0.0, 0.0);
    if (shape.classes > 1) {
      const at::Tensor lower = p.narrow(1, shape.height / 2, shape.height - shape.height / 2);
      const at::Tensor entropy = -at::xlogy(lower, lower).sum(0);
      result.certainty =
          1.0F - entropy.mean().item<float>() / static_cast<float>(std::log(shape.classes));
    } else {
      result.certainty = 1.0F;
    }
    const at::Tensor road = p.index_select(0, road_index).sum(0).clamp(0.0, 1.0).contiguous();
    const at::Tensor is_road = road.ge(options_.road_probability_threshold);
    const at::Tensor road_values = road.masked_select(is_road);
    if (road_values.numel() > 0) result.mean_road_confidence = road_values.mean().item<float>();
    const at::Tensor mask_u8 = is_road.to(at::kByte).contiguous();

    const cv::Mat probability_in(shape.height, shape.width, CV_32F, road.data_ptr<float>());
    const cv::Mat mask_in(shape.height, shape.width, CV_8U, mask_u8.data_ptr<uint8_t>());
    // The outputs wrap the result's vectors; resize writes into them (size and type match).
    cv::Mat probability_out(output_height, output_width, CV_32F, result.road_probability.data());
    cv::Mat mask_out(output_height, output_width, CV_8U, result.mask.data());
    cv::resize(probability_in, probability_out, probability_out.size(), 0, 0, cv::INTER_LINEAR);
    // INTER_NEAREST_EXACT samples at pixel centres as INTER_LINEAR does; plain INTER_NEAREST
    // is shifted by half a pixel, so mask and probability would disagree on downscales.
    cv::resize(mask_in, mask_out, mask_out.size(), 0, 0, cv::INTER_NEAREST_EXACT);
    if (probability_out.data != reinterpret_cast<uchar*>(result.road_probability.data()) ||
        mask_out.data != result.mask.data()) {
      return core::InternalError("cv::resize reallocated its output");
    }
  } catch (const std::exception& e) {
    return core::InternalError(std::string("road mask: ") + e.what());
  }
  result.road_pixel_count =
      static_cast<int>(std::count(result.mask.begin(), result.mask.end(), uint8_t{1}));
  return result;
}

}  // namespace autopilot::perception
