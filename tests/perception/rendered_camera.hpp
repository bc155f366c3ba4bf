#pragma once
// Tests that render the simulated campus through a perception::PinholeCamera: its intrinsics as
// the simulator's camera model (the simulator does not depend on perception).

#include "autopilot/perception/camera_model.hpp"
#include "autopilot/sim/depth_render.hpp"

namespace autopilot::testing {

inline sim::DepthCameraModel SimModelOf(const perception::PinholeCamera& c) {
  sim::DepthCameraModel m;
  m.width = c.width;
  m.height = c.height;
  m.fx_px = c.fx_px;
  m.fy_px = c.fy_px;
  m.cx_px = c.cx_px;
  m.cy_px = c.cy_px;
  return m;
}

}  // namespace autopilot::testing
