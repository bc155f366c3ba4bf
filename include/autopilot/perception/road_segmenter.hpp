#pragma once
// Road segmentation with ENet (libtorch): an RGB camera frame in, a road mask of the same size
// out, with the frame's sample time passed through and the mean road confidence.
//
// Units and frames: pixels of the camera image, row-major, row 0 at the top; RGB bytes
// interleaved (R, G, B per pixel); probabilities in [0, 1]; times in microseconds of whatever
// clock stamped the frame (passed through untouched).
//
// The network runs at Options::input_width_px x input_height_px (the frame is resized to it,
// area-averaged when shrinking); the mask is resized back to the frame by nearest neighbour.
// Inference runs under torch::InferenceMode with the batch norms folded into the convolutions
// (Options::fold_batch_norm) and, optionally, channels-last tensors.
//
// Thread safety: not thread-safe; one instance per thread (the segmentation task's). Segment()
// sets libtorch's intra-op thread count (process-wide default and the calling thread's OpenMP
// team) to intra_op_threads when it differs.
//
// Edges: Create() fails with NotFound for a missing weights file and InvalidArgument for a file
// that is not ENet weights or for bad options. Segment() refuses an empty frame or one whose
// buffer does not match width * height * 3 (InvalidArgument); it never throws. A frame without
// road gives an all-zero mask and mean_road_confidence 0.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::perception {

// A borrowed 8-bit RGB frame; the bytes must outlive the call that takes it.
struct RgbImageView {
  int width = 0;                 // columns, px
  int height = 0;                // rows, px
  std::span<const uint8_t> rgb;  // width * height * 3 bytes, row-major, R G B
  int64_t sample_time_us = 0;    // when the frame was exposed; passed through
};

struct RoadSegmentation {
  int64_t sample_time_us = 0;  // the frame's
  int width = 0;               // = the frame's width, px
  int height = 0;              // = the frame's height, px
  // 1 where the road probability >= road_probability_threshold, else 0; width * height.
  std::vector<uint8_t> mask;
  // The road probability per pixel, resized bilinearly to the frame; width * height.
  std::vector<float> road_probability;
  // Mean road probability over the road pixels (network resolution); 0 when there are none.
  float mean_road_confidence = 0.0F;
  int road_pixel_count = 0;  // mask pixels set, at the frame's size
  // How sure the network is of the ground in front, [0, 1] (RoadMaskResult::certainty): low on
  // a frame it cannot read (dark, overexposed, blurred, covered, the sky).
  float certainty = 0.0F;
  // What the frame's lower half (the ground in front) itself shows, at the network's input
  // size: the share of its pixels clipped dark or bright (the brightest channel <= 8 or
  // >= 250), and its
  // texture, the smaller of the mean absolute horizontal and vertical grey differences between
  // neighbours (grey levels per pixel: near 0 for a covered lens, the sky, or a blur along
  // either axis).
  float clipped_fraction = 0.0F;
  float texture = 0.0F;
  // Whether the frame can be read at all: texture >= Options::min_texture and clipped_fraction
  // <= Options::max_clipped_fraction. Its mask is still filled in; the road edges and the
  // not-road boundary leave an unusable frame alone.
  bool usable = true;
};

class RoadSegmenter {
 public:
  struct Options {
    std::string model_path;  // ENet weights written by tools/train_enet (models/enet_road.pt)
    // Network input, divisible by 8, [8, 4096]. The shipped weights were trained on crops at
    // 0.5-1.0 of CamVid's 480x360 scale: 320x240 sits mid-range (models/README.md).
    int input_width_px = 320;
    int input_height_px = 240;
    // Output channel of "road"; -1: the one the weights file names (tools/train_enet writes
    // it; 1 for a road / not-road file that does not say).
    int road_class_index = -1;
    float road_probability_threshold = 0.5F;  // [0, 1]
    int intra_op_threads = 2;                 // libtorch intra-op threads, [1, 64]
    bool fold_batch_norm = true;  // fold BN into the convolutions at load (inference only)
    bool channels_last = true;    // NHWC tensors and weights: faster here (bench/enet_bench)
    // A frame whose ground is flatter or more clipped than this is unusable (a covered lens,
    // the sky, a blur, an exposure far off). Texture is in grey levels per pixel at the input
    // size: both figures lie between clean frames (CamVid's training drives, rendered campus
    // frames) and the same frames degraded, at 320x240 (models/README.md); 0 and 1 turn them off.
    float min_texture = 1.3F;           // [0, 255]
    float max_clipped_fraction = 0.25F;  // [0, 1]

    core::Status Validate() const;
  };

  // Loads and prepares the weights; fails with the reason (see Edges).
  static core::StatusOr<RoadSegmenter> Create(const Options& options);

  RoadSegmenter(RoadSegmenter&&) noexcept;
  RoadSegmenter& operator=(RoadSegmenter&&) noexcept;
  ~RoadSegmenter();

  core::StatusOr<RoadSegmentation> Segment(const RgbImageView& frame);

  const Options& options() const { return options_; }
  int classes() const;

 private:
  struct Impl;
  RoadSegmenter(const Options& options, std::unique_ptr<Impl> impl);

  Options options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::perception
