#pragma once
// Tests that render the simulated campus through a perception::PinholeCamera: its intrinsics as
// the simulator's camera model (the simulator does not depend on perception); and a bare road
// with boxes on it whose places the tests know.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <vector>

#include "autopilot/perception/camera_model.hpp"
#include "autopilot/sim/depth_render.hpp"
#include "autopilot/sim/world.hpp"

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

// An axis-aligned box on the ground, map frame (m).
struct Box {
  double x0, y0, x1, y1, height;
};

// A service road along x through the origin (47 N, 8 E) with `boxes` on it, nothing else.
inline sim::World RoadWorldWith(const std::vector<Box>& boxes) {
  constexpr const char* kRoad =
      "<osm version='0.6'>"
      "<node id='1' lat='47.0' lon='7.9990'/><node id='2' lat='47.0' lon='8.0010'/>"
      "<way id='10'><nd ref='1'/><nd ref='2'/><tag k='highway' v='service'/></way></osm>";
  sim::World::Options o;
  o.origin = {47.0, 8.0, 0.0};
  o.parked_cars = o.bins = o.kerbs = o.pedestrians = 0;
  for (const Box& b : boxes) {
    sim::PlacedBox p;
    p.x_m = 0.5 * (b.x0 + b.x1);
    p.y_m = 0.5 * (b.y0 + b.y1);
    p.length_m = b.x1 - b.x0;
    p.width_m = b.y1 - b.y0;
    p.height_m = b.height;
    o.placed_boxes.push_back(p);
  }
  auto w = sim::World::FromOsmXml(kRoad, o);
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  return std::move(w).value();
}

// A point on or within `margin` of the box (and not above it by more).
inline bool NearBox(const Eigen::Vector3f& p, const Box& b, double margin) {
  return p.x() >= b.x0 - margin && p.x() <= b.x1 + margin && p.y() >= b.y0 - margin &&
         p.y() <= b.y1 + margin && p.z() <= b.height + margin;
}

}  // namespace autopilot::testing
