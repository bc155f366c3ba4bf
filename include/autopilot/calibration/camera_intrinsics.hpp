#pragma once
// Camera intrinsic calibration by Zhang's method (OpenCV): detects a planar checkerboard in each
// image (findChessboardCorners + cornerSubPix), rejects blurred or partial boards with a reason,
// and estimates the pinhole matrix and the Brown-Conrady distortion (k1 k2 p1 p2 k3) from the
// accepted views (calibrateCamera), with the reprojection error of each image.
//
// Units and frames: pixels with OpenCV's convention (the centre of the top-left pixel is (0, 0),
// x right, y down); the board frame has its origin at the first inner corner, x along the rows
// of inner corners, z out of the board away from the camera side; square size in metres, so the
// board poses come out in metres in the camera (optical) frame: x right, y down, z forward.
// Thread-safety: the calibrator is immutable after Create(); its methods are const and keep no
// state.
// Edges: an invalid image, a board not found (partial, occluded, or absent), a board whose
// corners touch the image border, or a blurred board (edge width above the limit) is rejected
// with its reason in ImageReport and takes no part in the fit; fewer accepted views than
// min_views, or views of different sizes, give an error status. OpenCV's model has no skew
// term: with estimate_skew the OpenCV solution is refined by Ceres (Levenberg-Marquardt over the
// intrinsics with skew and every view's pose, on the reprojection error); otherwise skew_px is 0.

#include <array>
#include <string>
#include <vector>

#include "autopilot/calibration/image.hpp"
#include "autopilot/core/status.hpp"

namespace autopilot::calibration {

// A pinhole camera with Brown-Conrady distortion, OpenCV's parameter order.
struct CameraIntrinsics {
  int width_px = 0;
  int height_px = 0;
  double fx_px = 0.0;
  double fy_px = 0.0;
  double cx_px = 0.0;
  double cy_px = 0.0;
  double skew_px = 0.0;  // K(0, 1): u = fx x + skew y + cx; 0 unless estimated
  double k1 = 0.0;       // radial, dimensionless (normalised image coordinates)
  double k2 = 0.0;
  double p1 = 0.0;  // tangential
  double p2 = 0.0;
  double k3 = 0.0;
};

struct CheckerboardDetection {
  bool accepted = false;
  std::string reason;                             // why rejected; empty when accepted
  std::vector<std::array<double, 2>> corners_px;  // inner corners, row by row, when found
  double edge_width_px = 0.0;  // mean 10-90 % edge rise width at the corners (0 if not found)
  bool touches_border = false;
};

struct ImageReport {
  int index = 0;  // position in the input vector
  CheckerboardDetection detection;
  double rms_reprojection_px = 0.0;  // accepted views only
  // Board pose in the camera frame: rotation vector (rad, axis * angle) and translation (m).
  std::array<double, 3> board_rotation_rad = {0.0, 0.0, 0.0};
  std::array<double, 3> board_translation_m = {0.0, 0.0, 0.0};
};

struct CameraCalibration {
  CameraIntrinsics intrinsics;
  double rms_reprojection_px = 0.0;  // over all accepted views' corners
  int num_accepted = 0;
  std::vector<ImageReport> images;  // one per input image, in input order
};

class CameraCalibrator {
 public:
  struct Options {
    int board_inner_cols = 9;      // inner corners along a row, [3, 50]
    int board_inner_rows = 6;      // inner corners along a column, [3, 50]
    double square_size_m = 0.025;  // side of one square, (0, 1]
    // Widest accepted mean edge rise (10-90 %) across the corners, px, (0, 50]. A sharp edge
    // rises within ~2 px; motion or defocus blur widens it.
    double max_edge_width_px = 3.5;
    // Corners nearer the image border than this are taken as a board cut by the border, px,
    // [0, 100].
    double border_margin_px = 4.0;
    // Half-size of the cornerSubPix search window, px, [2, 30].
    int subpix_window_px = 5;
    int min_views = 5;  // accepted views needed, [3, 1000]
    // Estimate k3 (wide-angle lenses); otherwise it is held at 0. For ordinary lenses k3 trades
    // against k2 and extrapolates badly outside the area the boards covered. Tangential terms
    // are always fitted.
    bool estimate_k3 = false;
    // Refine with a skew term (non-rectangular pixels, a sensor glued askew); off by default,
    // as modern sensors have none and it trades against cx.
    bool estimate_skew = false;

    core::Status Validate() const;
  };

  static core::StatusOr<CameraCalibrator> Create(const Options& options);

  // Finds the board in one image and judges it.
  CheckerboardDetection Detect(const GrayImage& image) const;

  // Detects the board in every image and calibrates from the accepted ones.
  core::StatusOr<CameraCalibration> Calibrate(const std::vector<GrayImage>& images) const;

  // Board corner positions in the board frame, metres, row by row (z = 0).
  std::vector<std::array<double, 3>> BoardPoints() const;

  // The board's pose in the camera frame from an accepted detection and known intrinsics
  // (solvePnP, iterative): rotation vector (rad) and translation (m) in `report`, with the
  // reprojection RMS. An error for a rejected detection or a failed solve.
  core::Status EstimatePose(const CheckerboardDetection& detection,
                            const CameraIntrinsics& intrinsics, ImageReport* report) const;

  const Options& options() const { return options_; }

 private:
  explicit CameraCalibrator(const Options& options) : options_(options) {}
  Options options_;
};

}  // namespace autopilot::calibration
