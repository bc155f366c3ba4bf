#pragma once
// Removes the ground from a 3D point cloud (depth camera or lidar): voxel-grid downsampling, then
// a RANSAC fit of a near-horizontal plane (PCL), returning the points that are not on it.
//
// Units and frames: metres and degrees; points in, points out and the plane are in base_link
// (x forward, y left, z up).
//
// Thread safety: Filter() is const and keeps no state; concurrent calls are safe.
//
// Edges: non-finite points and points beyond max_range_m are dropped first. When no acceptable
// ground plane is found (too few points, no plane within max_tilt_deg, a plane whose inliers form
// a line such as the foot of a wall, or a plane too far from expected_ground_z_m such as a table
// top) nothing is removed: every downsampled point is returned as an obstacle, ground_found is
// false and outcome says why. The fit is deterministic (PCL's RANSAC uses a fixed seed). PCL
// itself prints an error line to stderr when RANSAC finds no plane.

#include <Eigen/Core>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::perception {

struct GroundFilterResult {
  enum class Outcome {
    kGroundRemoved,
    kTooFewPoints,    // fewer downsampled points than min_ground_inliers
    kNoPlane,         // RANSAC found no plane within max_tilt_deg with min_ground_inliers
    kPlaneTooNarrow,  // inliers spread less than min_ground_spread_m across (a line)
    kPlaneOffGround,  // plane height under base_link too far from expected_ground_z_m
  };

  Outcome outcome = Outcome::kTooFewPoints;
  bool ground_found = false;  // outcome == kGroundRemoved
  // Downsampled points (voxel centroids) that are not ground; all of them when no ground.
  std::vector<Eigen::Vector3f> obstacle_points_base;
  // Best plane found (a, b, c, d): a x + b y + c z + d = 0, (a, b, c) unit, c > 0. Also set
  // when it was rejected (kPlaneTooNarrow, kPlaneOffGround); zero otherwise.
  Eigen::Vector4f ground_plane_base = Eigen::Vector4f::Zero();
  int ground_inlier_count = 0;      // downsampled points on the plane (removed when found)
  int input_point_count = 0;        // finite points within max_range_m
  int downsampled_point_count = 0;  // after the voxel grid
};

class GroundFilter {
 public:
  struct Options {
    float voxel_leaf_size_m = 0.05F;     // voxel grid edge, [0.01, 1]
    float max_range_m = 10.0F;           // points farther from base_link origin are dropped,
                                         // (0, 100]; also bounds the voxel grid's index range
    float distance_threshold_m = 0.05F;  // max point-to-plane distance of ground, (0, 0.5]
    float max_tilt_deg = 15.0F;          // max angle between plane normal and base_link z, (0, 45]
    int max_iterations = 200;            // RANSAC iterations, [1, 100000]
    int min_ground_inliers = 30;         // fewer inliers is no ground, [3, 10^7]
    float min_ground_spread_m = 0.1F;    // min std dev of inliers along their narrower in-plane
                                         // axis, [0, 10]; rejects lines (a wall's foot)
    float expected_ground_z_m = 0.0F;    // ground height at base_link origin, [-2, 2]
    float max_ground_z_error_m = 0.25F;  // accepted |plane z at origin - expected|, (0, 2]

    core::Status Validate() const;
  };

  // Fails with the reason when options.Validate() fails.
  static core::StatusOr<GroundFilter> Create(const Options& options);

  GroundFilterResult Filter(const std::vector<Eigen::Vector3f>& points_base) const;

  const Options& options() const { return options_; }

 private:
  explicit GroundFilter(const Options& options) : options_(options) {}

  Options options_;
};

}  // namespace autopilot::perception
