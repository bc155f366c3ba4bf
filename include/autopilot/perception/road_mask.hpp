#pragma once
// Turns a segmentation network's logits into a road mask: softmax over classes (libtorch), the
// summed probability of the road classes per pixel, a threshold, and a resize to the size the
// caller wants (OpenCV).
//
// Units and frames: pixels of the camera image the network saw, row-major, row 0 at the top;
// probabilities in [0, 1]. Logits are float32 [classes][height][width], row-major (CHW).
//
// Thread safety: Compute() is const and keeps no state, but it sets libtorch's intra-op thread
// count (a process-wide default, and the calling thread's OpenMP team size) to
// intra_op_threads when it differs; run it on one thread, the segmentation task's.
//
// Edges: a wrong buffer size, a road class outside [0, classes) or a zero size is refused with
// InvalidArgument. A pixel with a NaN or +inf logit gets road probability 0. An image without road
// has mean_road_confidence 0.

#include <cstdint>
#include <span>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::perception {

struct LogitsShape {
  int classes = 0;
  int height = 0;  // rows
  int width = 0;   // columns
};

struct RoadMaskResult {
  int width = 0;   // output columns
  int height = 0;  // output rows
  // 1 where road probability >= threshold at the logits' resolution, resized by nearest
  // neighbour; 0 elsewhere. Row-major, width * height.
  std::vector<uint8_t> mask;
  // Road probability resized bilinearly, row-major, width * height.
  std::vector<float> road_probability;
  // Mean road probability of the road pixels at the logits' resolution; 0 when there are none.
  float mean_road_confidence = 0.0F;
  int road_pixel_count = 0;  // mask pixels set, at the output size
  // How sure the network is of the ground in front: over the lower half of the logits, the mean
  // of 1 - H(p) / ln(classes), H the entropy of a pixel's class probabilities. 1 when every
  // pixel is one class for certain; 0 when every one is a toss-up (1 for a 1-class network).
  float certainty = 0.0F;
};

class RoadMask {
 public:
  struct Options {
    // Classes whose probabilities add up to "road". Default: Road in the CamVid 11-class order
    // ENet is trained with (Sky 0, Building 1, Pole 2, Road 3, Pavement 4, ...); add 4 to drive
    // on footpaths. Each in [0, classes), no repeats.
    std::vector<int> road_class_indices = {3};
    float road_probability_threshold = 0.5F;  // mask = probability >= this, [0, 1]
    int intra_op_threads = 1;                 // libtorch intra-op threads, [1, 64]
    int max_output_side_px = 4096;            // largest accepted output width or height, [1, 16384]

    core::Status Validate() const;
  };

  // Fails with the reason when options.Validate() fails.
  static core::StatusOr<RoadMask> Create(const Options& options);

  // logits: shape.classes * shape.height * shape.width floats, CHW.
  core::StatusOr<RoadMaskResult> Compute(std::span<const float> logits, const LogitsShape& shape,
                                         int output_width, int output_height) const;

  const Options& options() const { return options_; }

 private:
  explicit RoadMask(const Options& options) : options_(options) {}

  Options options_;
};

}  // namespace autopilot::perception
