#pragma once
// 2D scan-to-scan alignment (ICP): finds the pose of the current scan's frame in the reference
// scan's frame, with its covariance and a goodness figure, for lidar odometry.
//
// Units and frames: points in metres in base_link (x forward, y left) at the time of each scan;
// yaw in radians, counter-clockwise about z. The result `reference_from_current` maps a point
// of the current scan into the reference frame: p_ref = R(yaw) * p_cur + (x, y).
// Thread-safety: Match() is const and keeps no state; one instance may be shared by threads.
// Edges: non-finite points are dropped; fewer than `min_points` finite points in either scan,
// a goodness below `min_goodness` or a failure inside the library give valid = false and a
// reason. Match() never throws.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::estimation {

struct Pose2d {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

// Pose algebra: a * b, and a^-1 * b; yaw wrapped to (-pi, pi].
Pose2d Compose(const Pose2d& a, const Pose2d& b);
Pose2d Between(const Pose2d& a, const Pose2d& b);
double WrapAngle(double a_rad);

struct IcpResult {
  bool valid = false;
  std::string reason;             // Why the match is unusable; empty when valid.
  Pose2d reference_from_current;  // Pose of the current scan's frame in the reference frame.
  // Covariance of (x_m, y_m, yaw_rad) of reference_from_current, m^2, m*rad, rad^2.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  double goodness = 0.0;  // Fraction of current points with a correspondence, [0, 1].
  int iterations = 0;     // ICP iterations run.
};

class IcpMatcher {
 public:
  enum class Method {
    kClassic,             // Point-to-point ICP with a shrinking correspondence distance.
    kLevenbergMarquardt,  // Same correspondences, Levenberg-Marquardt update.
  };

  struct Options {
    Method method = Method::kClassic;
    // Iteration cap per match, [1, 1000].
    int max_iterations = 80;
    // Initial correspondence distance, m, (0, 10]. Must exceed the initial guess's error.
    double max_correspondence_distance_m = 0.75;
    // Correspondence distance below which the schedule stops shrinking, m,
    // (0, max_correspondence_distance_m].
    double min_correspondence_distance_m = 0.05;
    // Factor applied to the correspondence distance each time ICP converges, (0, 1).
    double correspondence_distance_decay = 0.5;
    // Stop when a step moves less than this, m, (0, 0.1].
    double min_step_m = 1e-6;
    // Stop when a step turns less than this, rad, (0, 0.1].
    double min_step_rad = 1e-6;
    // Point noise standard deviation that scales the covariance, m, (0, 1].
    double point_stddev_m = 0.02;
    // Use every n-th current point for correspondences, [1, 100]. 1 uses them all.
    int decimation = 1;
    // Fewest finite points in each scan, [3, 100000].
    int min_points = 30;
    // Goodness below which the match is reported invalid, [0, 1].
    double min_goodness = 0.5;

    core::Status Validate() const;
  };

  // Fails with the reason when `options` is invalid.
  static core::StatusOr<IcpMatcher> Create(const Options& options);

  // Aligns `current` to `reference`, starting from `initial_guess` (reference_from_current).
  IcpResult Match(const std::vector<Eigen::Vector2d>& reference,
                  const std::vector<Eigen::Vector2d>& current, const Pose2d& initial_guess) const;

  const Options& options() const { return options_; }

 private:
  explicit IcpMatcher(const Options& options) : options_(options) {}

  Options options_;
};

}  // namespace autopilot::estimation
