#pragma once
// RGB-D visual odometry: ORB features of the previous colour frame, lifted to 3D with its
// registered depth, matched (Hamming, ratio test) to the current frame's, and the camera's motion
// from 3D-2D PnP with RANSAC (OpenCV solvePnPRansac, refined on the inliers); then moved to
// base_link through the camera's mount and reduced to the planar increment the EKF fuses
// (RobotEkf::AddRelativePose with EkfSource::kVisualOdometry).
//
// Quality gate, failing soft with the reason: too dark (mean intensity), blurred (variance of
// the Laplacian), featureless (too few ORB features), too few matches with depth, too few RANSAC
// inliers or too small an inlier ratio, or a step the robot cannot make between two frames. A
// failed frame still becomes the reference of the next. Covariance: a per-axis floor scaled by
// sqrt(reference_inliers / inliers).
//
// Units and frames: metres, radians; the increment is base_link at the current frame in
// base_link at the previous one (x forward, y left, yaw counter-clockwise). Images: RGB, 3 bytes
// a pixel, row-major, of the camera's size; depth optical z in metres, 0 = none.
// Thread-safety: not thread-safe (keeps the previous frame); one instance per camera.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/perception/camera_model.hpp"

namespace autopilot::perception {

struct VoResult {
  bool valid = false;
  std::string reason;  // why not, when !valid
  double dx_m = 0.0, dy_m = 0.0, dyaw_rad = 0.0;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // dx, dy, dyaw
  int features = 0;                                          // ORB features of the current frame
  int matches = 0;  // ratio-test matches with depth in the previous frame
  int inliers = 0;
};

class RgbdOdometry {
 public:
  struct Options {
    int max_features = 1000;        // ORB, [50, 10000]
    int fast_threshold = 8;         // ORB's FAST corner threshold, [1, 100]
    int min_features = 60;          // fewer: featureless, [10, max_features]
    int min_inliers = 25;           // [6, 10000]
    double min_inlier_ratio = 0.3;  // of the matches, [0, 1]
    double ratio_test = 0.8;        // Lowe's, (0, 1]
    double reprojection_px = 2.0;   // RANSAC inlier threshold, (0, 20]
    double min_depth_m = 0.3;       // depth used for 3D points, [0, max_depth_m)
    double max_depth_m = 8.0;
    double min_mean_intensity = 25.0;  // darker: too dark, [0, 255]
    double min_laplacian_var = 15.0;   // below: blurred, [0, 1e6]
    double max_step_m = 0.5;           // larger frame-to-frame motion is rejected, (0, 10]
    double max_step_rad = 0.5;         // (0, pi]
    double stddev_xy_m = 0.01;         // at reference_inliers inliers
    double stddev_yaw_rad = 0.003;
    int reference_inliers = 200;
    core::Status Validate() const;
  };

  static core::StatusOr<std::unique_ptr<RgbdOdometry>> Create(const PinholeCamera& camera,
                                                              const Options& options);
  ~RgbdOdometry();

  // The motion since the previous frame; the first frame gives valid = false ("first frame").
  VoResult Process(const std::vector<std::uint8_t>& rgb, const std::vector<float>& depth_m);
  void Restart();

 private:
  struct Impl;
  explicit RgbdOdometry(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::perception
