#pragma once
// The robot's camera as a pinhole (intrinsics from the calibration tools, extrinsics to
// base_link): pixels to rays, a depth image to 3D points, and a pixel's ray onto the ground
// plane (how the segmentation's not-road boundary becomes obstacle points on the ground).
//
// Frames: base_link x forward, y left, z up, its origin on the ground (z = 0 is the ground
// plane); the optical frame x right, y down, z forward. The camera's mount: position in
// base_link, yaw about z (counter-clockwise) and pitch (positive looking down), no roll.
// Units: metres, radians, pixels (pixel centres at integer coordinates). Thread-safety: plain
// values and pure functions. Distortion is not modelled (undistort first; the Astra's depth is
// registered and undistorted by the device).

#include <Eigen/Core>
#include <optional>
#include <vector>

namespace autopilot::perception {

struct PinholeCamera {
  int width = 640;
  int height = 480;
  double fx_px = 570.0;
  double fy_px = 570.0;
  double cx_px = 319.5;
  double cy_px = 239.5;
  // Mount in base_link.
  double x_m = 0.2;
  double y_m = 0.0;
  double z_m = 0.3;
  double yaw_rad = 0.0;
  double pitch_rad = 0.0;

  Eigen::Vector3d Origin() const { return {x_m, y_m, z_m}; }
  // The ray through pixel (u, v) in base_link, scaled so its optical-z component is 1 (a point
  // at depth z is Origin() + z * Ray(u, v)).
  Eigen::Vector3d Ray(double u, double v) const;
  // A base_link point to its pixel; nullopt behind the camera.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p_base) const;
};

// Every `stride`-th pixel of a row-major depth image (optical z, metres; 0 or non-finite = no
// return) as a base_link point.
std::vector<Eigen::Vector3f> DepthToPoints(const PinholeCamera& camera,
                                           const std::vector<float>& depth_m, int stride = 1);

// Where the ray through pixel (u, v) meets the ground (base_link z = 0); nullopt when it points
// at or above the horizon or meets the ground beyond max_range_m.
std::optional<Eigen::Vector3d> PixelToGround(const PinholeCamera& camera, double u, double v,
                                             double max_range_m = 20.0);

}  // namespace autopilot::perception
