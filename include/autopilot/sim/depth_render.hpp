#pragma once
// The simulated depth camera (an Orbbec Astra: 640x480, 58 x 45 deg, 0.6-8 m): a depth image of
// the world by ray casting from a pinhole camera, each pixel's ray against the ground plane, the
// solids as vertical prisms (sides and tops: buildings, parked cars, kerbs, placed boxes) and
// the bins and pedestrians as vertical cylinders. What the lidar's plane misses - a kerb, a low
// box - is in it.
//
// Units and frames: metres, radians. The camera pose is in the map frame: position (z above the
// ground), yaw counter-clockwise from east, pitch positive looking down; the optical frame is
// the usual x right, y down, z forward. depth[v * width + u] is the z (along the optical axis)
// of the surface seen through pixel (u, v), 0 for no return (beyond max_range_m, sky, nearer
// than min_range_m). Thread-safety: a pure function of the world's current state.
// Cost: width x height rays against the solids within max_range_m; 160x120 takes a few ms.

#include <cstdint>
#include <random>
#include <vector>

#include "autopilot/sim/world.hpp"

namespace autopilot::sim {

struct DepthCameraModel {
  int width = 640;
  int height = 480;
  double fx_px = 570.0;
  double fy_px = 570.0;
  double cx_px = 319.5;
  double cy_px = 239.5;
  double min_range_m = 0.6;
  double max_range_m = 8.0;
  // Noise: the Astra's depth error grows with the square of the range (structured light).
  double noise_per_m2 = 0.0015;  // depth std = this * z^2, m
};

struct DepthCameraPose {
  double x_m = 0.0;
  double y_m = 0.0;
  double z_m = 0.3;
  double yaw_rad = 0.0;
  double pitch_rad = 0.0;  // positive: looking down
};

struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> depth_m;  // row-major, 0 = no return
};

// `rng` null: no noise.
DepthImage RenderDepth(const World& world, const DepthCameraPose& pose,
                       const DepthCameraModel& camera, std::mt19937_64* rng = nullptr);

// The registered colour frame (the Astra's RGB camera, same pose and intrinsics): each surface
// by what it is - road and footway asphalt, grass, walls, cars, kerbs, bins, people, sky - with a
// fixed texture anchored to the world (so features stay put as the camera moves), lit by
// `brightness` (1 = noon overcast). RGB, 3 bytes a pixel, row-major. Depth is returned too (the
// same rays; no noise), so a frame pair costs one cast.
struct RgbdImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  // width * height * 3
  std::vector<float> depth_m;     // as RenderDepth, without noise, no range limits but 30 m
  // What each pixel sees, in CamVid's 11-class order (the classes ENet is trained on): sky 0,
  // building 1, pole 2 (bins), road 3 (every drivable surface: road, footway, parking),
  // pavement 4 (kerb stones), tree 5 (grass and verges), car 8, pedestrian 9. width * height.
  std::vector<std::uint8_t> label;
};
// `rng` non-null adds sensor noise to the colour: Gaussian, `pixel_noise` digital numbers.
RgbdImage RenderRgbd(const World& world, const DepthCameraPose& pose,
                     const DepthCameraModel& camera, double brightness = 1.0,
                     std::mt19937_64* rng = nullptr, double pixel_noise = 0.0);

}  // namespace autopilot::sim
