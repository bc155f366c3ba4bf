#pragma once
// The depth camera's obstacles: depth image -> base_link points (PinholeCamera) -> voxel grid and
// RANSAC ground removal (GroundFilter, PCL) -> the points between min_height_m and max_height_m
// above the ground: what the costmap inserts. A kerb 12 cm high, below the lidar's plane, is in
// them; the ground, a ramp within the ground filter's tilt, and what the robot passes under are
// not.
//
// Units and frames: metres, base_link (z up, the ground at 0). Thread-safety: Detect() is const.
// Edges: an image whose size is not the camera's gives no points and says so; without a ground
// plane (kTooFewPoints, kNoPlane...) the height band is taken against z = 0.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/perception/camera_model.hpp"
#include "autopilot/perception/ground_filter.hpp"

namespace autopilot::perception {

struct DepthObstacleResult {
  std::vector<Eigen::Vector3f> obstacle_points_base;
  bool ground_found = false;
  int depth_points = 0;  // back-projected
  std::string note;      // "" or why there are none
};

class DepthObstacles {
 public:
  struct Options {
    int stride = 2;              // every n-th pixel, [1, 16]
    float min_height_m = 0.05F;  // above the ground plane, [0, 1]
    float max_height_m = 1.5F;   // the robot passes under what is higher, (min_height_m, 5]
    GroundFilter::Options ground;
    core::Status Validate() const;
  };
  static core::StatusOr<DepthObstacles> Create(const PinholeCamera& camera, const Options& options);

  DepthObstacleResult Detect(const std::vector<float>& depth_m) const;

 private:
  DepthObstacles(const PinholeCamera& camera, const Options& options, GroundFilter filter)
      : camera_(camera), options_(options), filter_(std::move(filter)) {}
  PinholeCamera camera_;
  Options options_;
  GroundFilter filter_;
};

}  // namespace autopilot::perception
