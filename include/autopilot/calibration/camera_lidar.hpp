#pragma once
// Camera - 2D lidar extrinsic calibration with a checkerboard (the thesis's method, after Zhang
// and Pless, IROS 2004). Per board pose the camera gives the board plane as the vector N along
// its normal with |N| its distance from the camera, so that the plane is N . x = |N|^2 (the
// thesis's N = -R3 (R3^T t) for the camera's pose in the board frame; with the board's pose in
// the camera frame, camera_from_board = (R, t), it reads N = R3 (R3^T t)); the lidar points on the
// board P_l = (x, y, 1) (homogeneous in the lidar's scan plane) satisfy N . H P_l = |N|^2 with H =
// [r1 r2 delta] (the first two columns of the rotation phi = camera_from_lidar, and its translation
// delta). H is solved by linear least squares over all poses, phi and delta are taken from it (r3 =
// r1 x r2, projected onto SO(3)), then the full 6-DoF transform is refined by Levenberg-Marquardt
// (Ceres, robust loss) on the point-to-plane distances, with its covariance.
//
// Units and frames: camera optical frame (x right, y down, z forward), lidar frame REP 103
// (x forward, y left, z up; the scan in its z = 0 plane), metres and radians. The result maps
// lidar points into the camera frame: p_camera = camera_from_lidar * p_lidar.
// Thread-safety: the calibrator is immutable; Calibrate() is const and keeps no state.
// Edges: poses whose board points cannot be segmented (fewer than min_points_per_pose in the
// window or on one line) are skipped with a reason; fewer usable poses than min_poses, board
// normals that do not span enough directions (all boards parallel), or an ill-conditioned
// linear system give an error status with the reason.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::calibration {

// One 2D lidar return, polar in the lidar frame.
struct LidarReturn {
  double angle_rad = 0.0;  // counter-clockwise from the lidar's x axis
  double range_m = 0.0;    // <= 0 or non-finite: no return
};

struct BoardObservation {
  // The board's pose from the camera (e.g. solvePnP on its corners): camera_from_board.
  Eigen::Matrix3d camera_from_board_rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d camera_from_board_translation_m = Eigen::Vector3d::Zero();
  std::vector<LidarReturn> scan;  // the whole scan taken with the board at this pose
};

struct PoseReport {
  int index = 0;
  bool used = false;
  std::string reason;  // why skipped
  int num_board_points = 0;
  double rms_plane_distance_m = 0.0;  // after refinement, used poses only
};

struct CameraLidarCalibration {
  Eigen::Isometry3d camera_from_lidar = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d linear_camera_from_lidar = Eigen::Isometry3d::Identity();  // before LM
  // Covariance of the refined parameters (angle-axis vector of the rotation [rad], translation
  // [m]) of camera_from_lidar, 6 x 6, scaled by the inliers' residual variance.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double rms_plane_distance_m = 0.0;  // over all used points, after refinement
  int num_points = 0;
  int num_poses_used = 0;
  int iterations = 0;
  double normal_spread = 0.0;  // smallest / largest singular value of the unit normals
  std::vector<PoseReport> poses;
};

class CameraLidarCalibrator {
 public:
  struct Options {
    // The window where the board is, in the lidar frame; points outside are ignored.
    double min_angle_rad = -0.8;  // [-pi, pi]
    double max_angle_rad = 0.8;   // (min_angle_rad, pi]
    double min_range_m = 0.3;     // [0, max_range_m)
    double max_range_m = 4.0;     // (min_range_m, 100]
    // Consecutive window points farther apart than this start a new segment; the longest
    // segment is taken as the board, m, (0, 5].
    double max_point_gap_m = 0.08;
    // Points farther than this from the segment's fitted line are dropped, m, (0, 1].
    double max_line_distance_m = 0.05;
    int min_points_per_pose = 8;  // [3, 100000]
    // Poses needed: the linear solution has 9 unknowns and each pose constrains 2. [5, 10000]
    int min_poses = 5;
    // Smallest accepted ratio of the unit normals' smallest to largest singular value, (0, 1).
    // Parallel boards give ~0; a board turned +-15 deg about two axes gives ~0.2.
    double min_normal_spread = 0.08;
    // Huber loss scale on the point-to-plane distance, m, (0, 1].
    double huber_scale_m = 0.02;
    int max_iterations = 100;  // [1, 1000]

    core::Status Validate() const;
  };

  static core::StatusOr<CameraLidarCalibrator> Create(const Options& options);

  core::StatusOr<CameraLidarCalibration> Calibrate(
      const std::vector<BoardObservation>& observations) const;

  // The board points of one scan, lidar frame (z = 0), m; an error says why there are none.
  core::StatusOr<std::vector<Eigen::Vector2d>> SegmentBoard(
      const std::vector<LidarReturn>& scan) const;

  const Options& options() const { return options_; }

 private:
  explicit CameraLidarCalibrator(const Options& options) : options_(options) {}
  Options options_;
};

}  // namespace autopilot::calibration
