#pragma once
// A depth frame inside the process (channel DEPTH_IMAGE, not logged: 77 kB at 160x120): the
// simulator's rendered Astra frame today, the OpenNI2 driver's later (issue 7).

#include <cstdint>
#include <vector>

#include "autopilot/core/time.hpp"

namespace autopilot::app {

struct DepthFrame {
  core::TimeUs time_us = 0;  // exposure time
  int width = 0;
  int height = 0;
  std::vector<float> depth_m;     // row-major optical z, 0 = no return
  std::vector<std::uint8_t> rgb;  // the registered colour frame, 3 bytes a pixel; empty = none
};

}  // namespace autopilot::app
