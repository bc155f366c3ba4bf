#pragma once
// 2D lidar SLAM over a log: scan-to-map odometry (ScanToMapOdometry), keyframes, loop closures
// found by matching a keyframe against the submap around an older keyframe near its estimated
// pose, and a pose graph optimised by Ceres with a Cauchy loss on the closures, so a false
// closure that slipped through bends the graph little.
//
// Keyframes: a scan becomes one when the odometry moved `keyframe_distance_m` or turned
// `keyframe_angle_rad` since the last. Closures: for each new keyframe, the nearest keyframe at
// least `loop_min_age_s` older within `loop_search_radius_m` (in the optimised frame) is the
// candidate; its submap (the keyframes within `submap_half_keyframes` of it) is matched with
// MRPT ICP (IcpMatcher) from the graph's relative pose; a match with goodness of at least
// `loop_min_goodness` and translation std under `loop_max_stddev_m` becomes an edge, and the
// graph is re-optimised at once so the next search starts from the corrected poses.
// Every scan's pose is its keyframe's optimised pose composed with the odometry since it.
//
// Units and frames as ScanToMapOdometry: sensor poses in the odometry frame of the first scan,
// metres and radians. Edge information: odometry edges sigma = `odometry_stddev_m` +
// `odometry_stddev_per_m` * distance (and the same in rad per rad turned); closure edges
// `loop_stddev_m`, `loop_stddev_rad`.
// Thread-safety: not thread-safe. Edges: bad options are refused by Create; a scan the
// odometry cannot use keeps its prediction (counted there); never throws.

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/estimation/icp_matcher.hpp"
#include "autopilot/estimation/scan_to_map.hpp"

namespace autopilot::estimation {

class LidarSlam {
 public:
  struct Options {
    ScanToMapOdometry::Options odometry;
    double keyframe_distance_m = 0.5;   // (0, 100].
    double keyframe_angle_rad = 0.35;   // (0, pi].
    double loop_search_radius_m = 5.0;  // (0, 1000].
    double loop_min_age_s = 30.0;       // [0, 1e6].
    int submap_half_keyframes = 5;      // [0, 100].
    double loop_min_goodness = 0.8;     // [0, 1].
    double loop_max_stddev_m = 0.05;    // (0, 10].
    double odometry_stddev_m = 0.01;    // (0, 10].
    double odometry_stddev_per_m = 0.02;  // [0, 10].
    double loop_stddev_m = 0.05;        // (0, 10].
    double loop_stddev_rad = 0.01;      // (0, 10].
    core::Status Validate() const;
  };

  struct Stats {
    int scans = 0;
    int keyframes = 0;
    int loop_candidates = 0;  // Matches tried.
    int loop_closures = 0;    // Accepted as edges.
    int optimisations = 0;
  };

  static core::StatusOr<std::unique_ptr<LidarSlam>> Create(const Options& options);
  ~LidarSlam();
  LidarSlam(const LidarSlam&) = delete;
  LidarSlam& operator=(const LidarSlam&) = delete;

  // Adds the next scan (as ScanToMapOdometry::Add); returns its pose in the optimised frame so
  // far.
  Pose2d Add(const std::vector<Eigen::Vector2d>& points, double t_s, const Pose2d& prediction,
             const Pose2d& start = {});
  // Optimises the whole graph once more and returns every scan's pose, in the order added.
  std::vector<Pose2d> Finish();

  Stats stats() const;

 private:
  struct Impl;
  explicit LidarSlam(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::estimation
