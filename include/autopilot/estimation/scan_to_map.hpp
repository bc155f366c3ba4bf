#pragma once
// 2D scan-to-map lidar odometry: each scan is registered against a local map of the recent
// scans (not only the previous one) by point-to-line ICP with a robust kernel, whose
// correspondence threshold follows the observed prediction error (the adaptive threshold of
// Vizzo et al., "KISS-ICP", RA-L 2023, in 2D), and the map keeps moving things out.
//
// Local map: a hash of square voxels in the odometry frame, each holding a few points with the
// normal of the scan line they came from. Voxels farther than `map_radius_m` from the robot are
// dropped. A voxel takes part in matching once its points have been seen for at least
// `static_min_span_s` (first to last hit): a wall is seen scan after scan in the same voxels, a
// person or a car walking past leaves each voxel within a fraction of that, so moving things
// neither enter the match nor hold the odometry still. For `static_min_span_s` after a new
// map's first scan the scans are registered against the first scan alone and only mark its
// voxels as seen again: their own points, a person walking along among them, would otherwise
// be confirmed by the very scans they were matched with. Later, when fewer than
// `min_confirmed_voxels` are confirmed, every voxel matches.
//
// Registration: Gauss-Newton on point-to-line residuals n . (T p - q) (point-to-point where the
// map point has no line-like neighbourhood; a point slid along the line past `max_slide_m` has
// no correspondence), Geman-McClure weights whose scale starts at the
// threshold and halves each iteration down to sigma / 3, correspondences within 3 sigma, sigma
// being the RMS of past prediction corrections (the displacement a correction causes at the
// scan's points), starting at `initial_threshold_m`. It starts from the prediction, from
// constant velocity and from standing still, and refines the start of lowest robust cost.
//
// Units and frames: points in metres in the sensor frame of each scan (x forward, y left),
// already deskewed; poses are the sensor's pose in the odometry frame of the first scan, yaw in
// radians counter-clockwise. `prediction` is the sensor's motion since the previous scan in the
// previous scan's frame (wheel odometry, or a constant-velocity model when there is none).
// Covariance: sigma_r^2 H^-1 of the final Gauss-Newton step (x, y, yaw of the new pose, world
// axes; m^2, m rad, rad^2). Degeneracy: the smallest eigenvalue of the translational
// point-to-line information per matched point, in [0, 1] (about 0.5 in a room, near 0 along a
// corridor), with its direction in the sensor frame.
// Thread-safety: not thread-safe; one instance per thread.
// Edges: non-finite points are dropped; a scan with fewer than `min_points` points or a match
// with fewer than `min_correspondences` correspondences keeps the prediction (valid = false,
// with the reason) and, past the first scan, is not added to the map. Never throws.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/estimation/icp_matcher.hpp"

namespace autopilot::estimation {

class ScanToMapOdometry {
 public:
  struct Options {
    // Map voxel edge, m, [0.02, 5]. Correspondences are searched in the voxels within the
    // threshold of a point, at most `search_reach_voxels` each way, [1, 5] (2: at least
    // 0.5 m; wider prediction errors are the start hypotheses' job, and a 720-point scan's
    // p99 stays a few milliseconds).
    double voxel_size_m = 0.25;
    int search_reach_voxels = 2;
    // Most points one voxel keeps, [1, 100].
    int max_points_per_voxel = 8;
    // A new point closer than this to one already in its voxel is not stored, m, [0, 1].
    double min_point_spacing_m = 0.05;
    // A point-to-line correspondence whose point lies farther than this along the line from
    // its map point does not count (the line ends before it), m, (0, 10]: half a voxel, as
    // the points a voxel keeps along a line are at most that far apart.
    double max_slide_m = 0.125;
    // Voxels farther than this from the sensor are dropped, m, [1, 1000].
    double map_radius_m = 40.0;
    // Sigma before any correction has been observed, m, (0, 10].
    double initial_threshold_m = 0.5;
    // Sigma never falls below this, m, (0, 1]: a few centimetres of range noise.
    double min_sigma_m = 0.03;
    // Predictions moving less than this, m, do not adapt sigma (a standing robot's zero
    // correction says nothing about the prediction's error), [0, 10].
    double min_motion_m = 0.05;
    // Gauss-Newton iterations per scan, [1, 500], and the step below which it stops, m and rad.
    int max_iterations = 50;
    // Iterations that rank the start hypotheses (prediction, constant velocity, standing
    // still), [1, 100].
    int candidate_iterations = 5;
    double convergence_m = 1e-4;
    double convergence_rad = 1e-5;
    // Scan neighbours (each side, in beam order) used for a point's normal, [1, 20], and how
    // far they may be, m, (0, 5]. A neighbourhood that is not line-like gives no normal.
    int normal_half_window = 3;
    double normal_radius_m = 0.3;
    double normal_max_flatness = 0.1;  // lambda_min / lambda_max of a line, (0, 1].
    // Moving-thing filter: a voxel matches once seen over at least this long, s, [0, 60];
    // 0 matches every voxel.
    double static_min_span_s = 1.0;
    // Confirmed voxels needed before unconfirmed ones are left out of the match, [0, 1e6].
    int min_confirmed_voxels = 30;
    // Fewest scan points, and fewest correspondences of a valid match, [3, 100000].
    int min_points = 30;
    int min_correspondences = 20;
    // Degeneracy, [0, 0.5]: below this smallest eigen ratio (a lone wall, a bare corridor) the
    // match pins nothing along the weak direction, where point-to-line costs the same at every
    // offset; the translation there is the prediction's (solution remapping, Zhang et al.,
    // ICRA 2016), so the map, the pose and the next prediction follow the motion there
    // instead of wherever the match slid. 0: off. (LidarOdometry's degenerate_eigen_ratio.)
    double degenerate_eigen_ratio = 0.03;

    core::Status Validate() const;
  };

  struct Result {
    bool valid = false;
    std::string reason;  // Why the prediction was kept; empty when valid.
    Pose2d pose;         // Sensor pose in the odometry frame.
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
    int correspondences = 0;
    double overlap = 0.0;  // Fraction of the scan's points with a correspondence, [0, 1].
    int iterations = 0;
    double sigma_m = 0.0;  // Threshold scale used for this scan.
    double min_eigen_ratio = 0.0;
    Eigen::Vector2d weak_direction = Eigen::Vector2d::UnitX();  // In the new pose's sensor frame.
    bool degenerate = false;  // Below degenerate_eigen_ratio: along weak_direction, the prediction.
    int map_voxels = 0;
    int confirmed_voxels = 0;
  };

  static core::StatusOr<std::unique_ptr<ScanToMapOdometry>> Create(const Options& options);
  ~ScanToMapOdometry();
  ScanToMapOdometry(const ScanToMapOdometry&) = delete;
  ScanToMapOdometry& operator=(const ScanToMapOdometry&) = delete;

  // Registers the next scan (points in beam order, sensor frame, time t_s) with `prediction`
  // the motion since the previous scan; the first scan starts the map at `start` and returns it.
  Result Add(const std::vector<Eigen::Vector2d>& points, double t_s, const Pose2d& prediction,
             const Pose2d& start = {});
  // Forgets the map and the threshold statistics; the next scan starts again.
  void Reset();

  int scans() const;
  const Options& options() const;

 private:
  struct Impl;
  explicit ScanToMapOdometry(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::estimation
