#pragma once
// ICP lidar odometry for the YDLIDAR X4: deskews each scan with the motion estimate over the
// revolution, matches it against a keyscan (MRPT CICP through IcpMatcher), checks the match's
// geometry for degeneracy (corridors, open space), and returns the relative pose since the
// previous scan with a covariance that says how far to trust it, for RobotEkf::AddRelativePose.
//
// Units and frames: points in metres in base_link (x forward, y left), each with its own sample
// time (an X4 revolution takes ~140 ms, so the robot moves during a scan). A scan's reference
// time `t_us` is the time its points are deskewed to (use the last point's time). The prior is
// the EKF's forward speed (m/s) and yaw rate (rad/s), held constant over the revolution and
// between scans. The output increment is the pose of base_link at this scan's t_us in base_link
// at the previous scan's t_us.
//
// Degeneracy: the translational part of the final match's point-to-line information matrix,
// sum n n^T over the matched points (n the keyscan's local normal at the correspondence), per
// matched point. Its smallest eigenvalue (in [0, 0.5]: 0.3-0.5 in a room, ~0.01 along a
// corridor) below `degenerate_eigen_ratio` marks the weak direction: the translation along it
// is taken from the prior and its variance is raised by `degenerate_stddev_m`^2 (or the match
// is rejected when `reject_degenerate`). Too few points (open space) or a low overlap reject
// the match, and so does one ICP is too unsure of (a translation standard deviation above
// `max_stddev_m`: a few scattered points, which ICP tends to match back onto the keyscan's own
// alignment, reading too little motion scan after scan: fused, that systematic error would
// drag the estimate back however wide its variance); the prior carries the pose through it.
//
// Keyscan policy: a new keyscan is taken when the current scan is more than `keyscan_distance_m`
// or `keyscan_angle_rad` from it, its overlap falls below `keyscan_min_overlap`, or a match fails.
// With `matcher` = kScanToMap the scan is registered against ScanToMapOdometry's local map
// instead (a person walking beside the car stays out of it); deskew, the degeneracy handling,
// the covariance floor and the uncertainty limit are the same, the keyscan fields unused.
// Thread-safety: not thread-safe (keeps the keyscan); one instance per thread.
// Edges: an empty scan, non-finite points or times, a scan older than the previous one, or a gap
// above `max_gap_s` give valid = false with a reason (and restart on the next scan); never throws.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/estimation/icp_matcher.hpp"
#include "autopilot/estimation/robot_ekf.hpp"
#include "autopilot/estimation/scan_to_map.hpp"

namespace autopilot::estimation {

struct ScanPoint {
  double x_m = 0.0;  // base_link at t_us.
  double y_m = 0.0;
  int64_t t_us = 0;
};

struct LidarScan {
  int64_t t_us = 0;  // Reference time: points are deskewed to base_link at this time.
  std::vector<ScanPoint> points;
};

// The motion estimate used for deskew and as the ICP initial guess (from EkfEstimate).
struct MotionPrior {
  bool valid = false;  // False: assume standing still, no deskew.
  double speed_mps = 0.0;
  double yaw_rate_radps = 0.0;
};

struct LidarOdometryResult {
  bool valid = false;
  std::string reason;            // Why there is no increment; empty when valid.
  RelativePoseSample increment;  // Previous scan -> this scan, with covariance.
  bool degenerate = false;       // The weak direction was inflated.
  double min_eigen_ratio = 0.0;  // Smallest translational information per point, [0, 0.5].
  Eigen::Vector2d weak_direction = Eigen::Vector2d::UnitX();  // In this scan's base_link.
  double overlap = 0.0;                                       // ICP goodness, [0, 1].
  bool new_keyscan = false;                                   // This scan became the keyscan.
  int icp_iterations = 0;
};

class LidarOdometry {
 public:
  enum class Matcher {
    kKeyscan,    // MRPT CICP against the keyscan (the policy below).
    kScanToMap,  // ScanToMapOdometry: a local voxel map of recent scans; moving things kept out.
  };

  struct Options {
    Matcher matcher = Matcher::kKeyscan;
    ScanToMapOdometry::Options scan_to_map;  // Its options, for Matcher::kScanToMap.
    IcpMatcher::Options icp;  // The matcher's own options.
    // Keyscan policy.
    double keyscan_distance_m = 0.5;    // (0, 10].
    double keyscan_angle_rad = 0.35;    // (0, pi].
    double keyscan_min_overlap = 0.75;  // [0, 1].
    // Degeneracy check.
    double degenerate_eigen_ratio = 0.03;  // [0, 1].
    bool reject_degenerate = false;
    double degenerate_stddev_m = 1.0;    // (0, 100].
    int normal_neighbours = 5;           // Points for each keyscan normal, [3, 50].
    double normal_max_distance_m = 0.3;  // Neighbours farther than this are ignored, (0, 5].
    // Covariance floor added to ICP's, m and rad, (0, 10].
    double min_stddev_m = 0.01;
    double min_stddev_rad = 0.002;
    // ICP's translation standard deviation above this (before the floor): no match, m, (0, 100].
    double max_stddev_m = 0.15;
    // Points closer than this (the robot itself) or farther are dropped, m.
    double min_range_m = 0.12;
    double max_range_m = 10.0;
    // A gap between scans above this restarts, s, (0, 10].
    double max_gap_s = 1.0;
    core::Status Validate() const;
  };

  static core::StatusOr<std::unique_ptr<LidarOdometry>> Create(const Options& options);
  ~LidarOdometry();
  LidarOdometry(const LidarOdometry&) = delete;
  LidarOdometry& operator=(const LidarOdometry&) = delete;

  // Processes one scan. The first scan (or the first after a restart) only sets the keyscan.
  LidarOdometryResult Process(const LidarScan& scan, const MotionPrior& prior);
  // Forgets the keyscan.
  void Restart();

  // A scan from one revolution of polar samples (the X4 driver's angle_rad / range_m, in
  // base_link, in measurement order): sample i of n gets the time start + (end - start) i/(n-1),
  // the reference time is `end_us`. Non-finite or non-positive ranges are dropped; arrays of
  // different lengths use the shorter.
  static LidarScan FromRevolution(const std::vector<double>& angle_rad,
                                  const std::vector<double>& range_m, int64_t start_us,
                                  int64_t end_us);
  // Deskew alone (exposed for tests): points of `scan` in base_link at scan.t_us.
  static std::vector<Eigen::Vector2d> Deskew(const LidarScan& scan, const MotionPrior& prior);
  // Pose of base_link after dt_s of constant speed and yaw rate, in base_link at the start.
  static Pose2d Arc(double speed_mps, double yaw_rate_radps, double dt_s);

  const Options& options() const;

 private:
  struct Impl;
  explicit LidarOdometry(std::unique_ptr<Impl> impl);
  LidarOdometryResult ProcessAgainstMap(std::vector<Eigen::Vector2d> points, int64_t t_us,
                                        const MotionPrior& prior);
  // A new local map from this scan (invalid result; new_keyscan when it started).
  LidarOdometryResult StartMap(const std::vector<Eigen::Vector2d>& points, int64_t t_us);
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::estimation
