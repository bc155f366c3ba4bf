#pragma once
// Test scenes of known ground truth for the camera calibrations: a checkerboard rendered through
// a pinhole camera with Brown-Conrady distortion (per-pixel ray cast, 3x3 supersampling), and
// random board poses that keep the whole board in view.

#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "autopilot/calibration/camera_intrinsics.hpp"
#include "autopilot/calibration/camera_lidar.hpp"
#include "autopilot/calibration/image.hpp"

namespace autopilot::calibration::testing {

struct BoardGeometry {
  int inner_cols = 9;
  int inner_rows = 6;
  double square_size_m = 0.04;
  // Board corners in the board frame, m: the white margin included.
  double MinX() const { return -2.0 * square_size_m; }
  double MaxX() const { return (inner_cols + 1) * square_size_m; }
  double MinY() const { return -2.0 * square_size_m; }
  double MaxY() const { return (inner_rows + 1) * square_size_m; }
};

struct Pose {
  cv::Matx33d rotation;  // camera_from_board
  cv::Vec3d translation_m;
};

class BoardRenderer {
 public:
  BoardRenderer(const CameraIntrinsics& camera, const BoardGeometry& board);
  // Renders the board at `pose` with Gaussian noise (grey levels) and an optional Gaussian
  // blur (sigma in px, 0 = none).
  GrayImage Render(const Pose& pose, double noise_sigma, double blur_sigma_px,
                   std::mt19937& rng) const;
  // True when the whole board (with its margin) projects at least `margin_px` inside the image.
  bool FullyVisible(const Pose& pose, double margin_px) const;
  cv::Mat CameraMatrix() const;
  cv::Mat Distortion() const;

 private:
  CameraIntrinsics camera_;
  BoardGeometry board_;
  std::vector<cv::Point2f> rays_;  // undistorted normalised coordinates of each subsample
};

// A random pose with the board's centre `distance_m` ahead and tilted up to `max_tilt_rad`.
Pose RandomBoardPose(const BoardGeometry& board, double min_distance_m, double max_distance_m,
                     double max_tilt_rad, std::mt19937& rng);

cv::Matx33d RotationFromVector(const cv::Vec3d& rvec);

// A 720-beam 2D scan of the board (margin included) from a lidar at camera_from_lidar, range
// noise `noise_m`; beams that miss it hit a wall 6 m away.
std::vector<LidarReturn> ScanBoard(const Pose& camera_from_board, const Pose& camera_from_lidar,
                                   const BoardGeometry& board, double noise_m, std::mt19937& rng);

}  // namespace autopilot::calibration::testing
