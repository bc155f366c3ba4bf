#pragma once
// A depth frame inside the process (channel DEPTH_IMAGE, not logged: 77 kB at 160x120): the
// simulator's rendered Astra frame, or on the robot the camera task's (drivers::RgbdCamera).

#include <cstdint>
#include <vector>

#include "autopilot/core/time.hpp"

namespace autopilot::perception {

struct DepthFrame {
  core::TimeUs time_us = 0;  // exposure time
  int width = 0;
  int height = 0;
  std::vector<float> depth_m;     // row-major optical z, 0 = no return
  std::vector<std::uint8_t> rgb;  // the registered colour frame, 3 bytes a pixel; empty = none
};

// The road mask of one segmented colour frame with that frame (channel ROAD_MASK, not logged),
// for the viewers' overlay.
struct RoadMask {
  core::TimeUs time_us = 0;  // the frame's exposure time
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;   // the frame, 3 bytes a pixel
  std::vector<std::uint8_t> mask;  // 1 = road, one byte a pixel
  bool usable = true;              // the frame could be read (RoadSegmentation::usable)
};

// The segmentation's not-road boundary of one frame (channel ROAD_BOUNDARY, not logged), for the
// costmap: points on the ground in base_link at the frame's time, with their not-road
// probability (perception::FindRoadBoundary).
struct RoadBoundary {
  core::TimeUs time_us = 0;  // the frame's exposure time
  std::vector<float> x_m;    // base_link, forward
  std::vector<float> y_m;    // base_link, left
  std::vector<float> confidence;
};

}  // namespace autopilot::perception
