#include "autopilot/calibration/camera_intrinsics.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "checks.hpp"

namespace autopilot::calibration {
namespace {

using internal::InRange;

std::string Fmt(double v, int decimals = 2) { return internal::FormatFixed(v, decimals); }

// Reprojection of one board corner with the full model (OpenCV's distortion plus skew):
// intrinsics (fx fy cx cy skew k1 k2 p1 p2 k3), the view's angle-axis and translation.
struct ReprojectionResidual {
  ReprojectionResidual(const cv::Point3f& board, const cv::Point2f& pixel)
      : board_(board), pixel_(pixel) {}
  template <typename T>
  bool operator()(const T* const k, const T* const rotation, const T* const translation,
                  T* residual) const {
    const T p[3] = {T(board_.x), T(board_.y), T(board_.z)};
    T q[3];
    ceres::AngleAxisRotatePoint(rotation, p, q);
    const T x = (q[0] + translation[0]) / (q[2] + translation[2]);
    const T y = (q[1] + translation[1]) / (q[2] + translation[2]);
    const T r2 = x * x + y * y;
    const T radial = T(1.0) + k[5] * r2 + k[6] * r2 * r2 + k[9] * r2 * r2 * r2;
    const T xd = x * radial + T(2.0) * k[7] * x * y + k[8] * (r2 + T(2.0) * x * x);
    const T yd = y * radial + k[7] * (r2 + T(2.0) * y * y) + T(2.0) * k[8] * x * y;
    residual[0] = k[0] * xd + k[4] * yd + k[2] - T(pixel_.x);
    residual[1] = k[1] * yd + k[3] - T(pixel_.y);
    return true;
  }
  cv::Point3f board_;
  cv::Point2f pixel_;
};

// The model's projection of board points (the residual above in doubles): cv::projectPoints
// ignores K(0, 1).
std::vector<cv::Point2d> Project(const std::vector<cv::Point3f>& board, const cv::Mat& rvec,
                                 const cv::Mat& tvec, const cv::Mat& camera, const cv::Mat& dist) {
  const double k[10] = {camera.at<double>(0, 0), camera.at<double>(1, 1), camera.at<double>(0, 2),
                        camera.at<double>(1, 2), camera.at<double>(0, 1), dist.at<double>(0),
                        dist.at<double>(1),      dist.at<double>(2),      dist.at<double>(3),
                        dist.at<double>(4)};
  const double r[3] = {rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)};
  const double t[3] = {tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)};
  std::vector<cv::Point2d> out;
  for (const auto& p : board) {
    double residual[2];
    ReprojectionResidual(p, cv::Point2f(0.0f, 0.0f))(k, r, t, residual);
    out.emplace_back(residual[0], residual[1]);
  }
  return out;
}

cv::Mat View(const GrayImage& image) {
  // OpenCV only reads through this header; the const_cast does not lead to writes.
  return cv::Mat(image.height_px, image.width_px, CV_8UC1,
                 const_cast<std::uint8_t*>(image.pixels.data()));
}

}  // namespace

core::Status CameraCalibrator::Options::Validate() const {
  if (board_inner_cols < 3 || board_inner_cols > 50 || board_inner_rows < 3 ||
      board_inner_rows > 50) {
    return core::InvalidArgumentError(
        "board_inner_cols and board_inner_rows must be in [3, 50], got " +
        std::to_string(board_inner_cols) + " x " + std::to_string(board_inner_rows));
  }
  if (board_inner_cols == board_inner_rows) {
    // A square grid of inner corners has a 90-degree ambiguity in its orientation.
    return core::InvalidArgumentError(
        "board_inner_cols must differ from board_inner_rows (a square corner grid is ambiguous)");
  }
  if (!InRange(square_size_m, 1e-6, 1.0)) {
    return core::InvalidArgumentError("square_size_m must be in (0, 1], got " +
                                      std::to_string(square_size_m));
  }
  if (!InRange(max_edge_width_px, 1e-6, 50.0)) {
    return core::InvalidArgumentError("max_edge_width_px must be in (0, 50], got " +
                                      std::to_string(max_edge_width_px));
  }
  if (!InRange(border_margin_px, 0.0, 100.0)) {
    return core::InvalidArgumentError("border_margin_px must be in [0, 100], got " +
                                      std::to_string(border_margin_px));
  }
  if (subpix_window_px < 2 || subpix_window_px > 30) {
    return core::InvalidArgumentError("subpix_window_px must be in [2, 30], got " +
                                      std::to_string(subpix_window_px));
  }
  if (min_views < 3 || min_views > 1000) {
    return core::InvalidArgumentError("min_views must be in [3, 1000], got " +
                                      std::to_string(min_views));
  }
  return core::Status::Ok();
}

core::StatusOr<CameraCalibrator> CameraCalibrator::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return CameraCalibrator(options);
}

std::vector<std::array<double, 3>> CameraCalibrator::BoardPoints() const {
  std::vector<std::array<double, 3>> points;
  for (int r = 0; r < options_.board_inner_rows; ++r) {
    for (int c = 0; c < options_.board_inner_cols; ++c) {
      points.push_back({c * options_.square_size_m, r * options_.square_size_m, 0.0});
    }
  }
  return points;
}

CheckerboardDetection CameraCalibrator::Detect(const GrayImage& image) const {
  CheckerboardDetection d;
  if (!image.Valid()) {
    d.reason = "invalid image: " + std::to_string(image.width_px) + " x " +
               std::to_string(image.height_px) + " px with " + std::to_string(image.pixels.size()) +
               " bytes";
    return d;
  }
  const cv::Mat gray = View(image);
  const cv::Size pattern(options_.board_inner_cols, options_.board_inner_rows);
  std::vector<cv::Point2f> corners;
  const bool found = cv::findChessboardCorners(
      gray, pattern, corners,
      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
  if (!found) {
    d.reason = "board not found: all " + std::to_string(options_.board_inner_cols) + " x " +
               std::to_string(options_.board_inner_rows) +
               " inner corners must be visible (partial, occluded or badly blurred board)";
    return d;
  }
  cv::cornerSubPix(gray, corners, cv::Size(options_.subpix_window_px, options_.subpix_window_px),
                   cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
  for (const auto& c : corners) d.corners_px.push_back({c.x, c.y});

  const double m = options_.border_margin_px;
  for (const auto& c : corners) {
    if (c.x < m || c.y < m || c.x > image.width_px - 1 - m || c.y > image.height_px - 1 - m) {
      d.touches_border = true;
    }
  }
  if (d.touches_border) {
    d.reason = "partial board: corners within " + Fmt(m, 1) +
               " px of the image border (the board is cut by the frame)";
    return d;
  }
  // Mean 10-90 % rise width of the board's edges, px (OpenCV's sharpness measure).
  const cv::Scalar sharpness = cv::estimateChessboardSharpness(gray, pattern, corners);
  d.edge_width_px = sharpness[0];
  if (!(d.edge_width_px <= options_.max_edge_width_px)) {
    d.reason = "blurred board: mean edge width " + Fmt(d.edge_width_px) + " px > " +
               Fmt(options_.max_edge_width_px) + " px";
    return d;
  }
  d.accepted = true;
  return d;
}

core::StatusOr<CameraCalibration> CameraCalibrator::Calibrate(
    const std::vector<GrayImage>& images) const {
  CameraCalibration result;
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<int> accepted_index;
  std::vector<cv::Point3f> board;
  for (const auto& p : BoardPoints()) {
    board.emplace_back(static_cast<float>(p[0]), static_cast<float>(p[1]),
                       static_cast<float>(p[2]));
  }
  cv::Size size;
  for (size_t i = 0; i < images.size(); ++i) {
    ImageReport report;
    report.index = static_cast<int>(i);
    report.detection = Detect(images[i]);
    if (report.detection.accepted) {
      const cv::Size this_size(images[i].width_px, images[i].height_px);
      if (size.area() == 0) size = this_size;
      if (this_size != size) {
        return core::InvalidArgumentError(
            "image " + std::to_string(i) + " is " + std::to_string(this_size.width) + " x " +
            std::to_string(this_size.height) + " px, the first accepted one " +
            std::to_string(size.width) + " x " + std::to_string(size.height));
      }
      std::vector<cv::Point2f> pts;
      for (const auto& c : report.detection.corners_px) {
        pts.emplace_back(static_cast<float>(c[0]), static_cast<float>(c[1]));
      }
      image_points.push_back(pts);
      object_points.push_back(board);
      accepted_index.push_back(static_cast<int>(i));
    }
    result.images.push_back(report);
  }
  result.num_accepted = static_cast<int>(accepted_index.size());
  if (result.num_accepted < options_.min_views) {
    std::string reasons;
    for (const auto& r : result.images) {
      if (!r.detection.accepted && reasons.size() < 400) {
        reasons += "; image " + std::to_string(r.index) + ": " + r.detection.reason;
      }
    }
    return core::FailedPreconditionError("only " + std::to_string(result.num_accepted) + " of " +
                                         std::to_string(images.size()) + " views accepted, need " +
                                         std::to_string(options_.min_views) + reasons);
  }

  cv::Mat camera_matrix = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat dist = cv::Mat::zeros(5, 1, CV_64F);
  std::vector<cv::Mat> rvecs;
  std::vector<cv::Mat> tvecs;
  const int flags = options_.estimate_k3 ? 0 : cv::CALIB_FIX_K3;
  const double rms = cv::calibrateCamera(
      object_points, image_points, size, camera_matrix, dist, rvecs, tvecs, flags,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
  if (!std::isfinite(rms)) return core::InternalError("calibrateCamera gave a non-finite error");
  if (options_.estimate_skew) {
    double k[10] = {camera_matrix.at<double>(0, 0),
                    camera_matrix.at<double>(1, 1),
                    camera_matrix.at<double>(0, 2),
                    camera_matrix.at<double>(1, 2),
                    0.0,
                    dist.at<double>(0),
                    dist.at<double>(1),
                    dist.at<double>(2),
                    dist.at<double>(3),
                    dist.at<double>(4)};
    std::vector<std::array<double, 6>> poses(rvecs.size());
    ceres::Problem problem;
    for (size_t v = 0; v < rvecs.size(); ++v) {
      for (int a = 0; a < 3; ++a) {
        poses[v][static_cast<size_t>(a)] = rvecs[v].at<double>(a);
        poses[v][static_cast<size_t>(3 + a)] = tvecs[v].at<double>(a);
      }
      for (size_t j = 0; j < object_points[v].size(); ++j) {
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 10, 3, 3>(
                new ReprojectionResidual(object_points[v][j], image_points[v][j])),
            nullptr, k, poses[v].data(), poses[v].data() + 3);
      }
    }
    if (!options_.estimate_k3) problem.SetManifold(k, new ceres::SubsetManifold(10, {9}));
    ceres::Solver::Options solver;
    solver.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    solver.linear_solver_type = ceres::SPARSE_SCHUR;
    solver.max_num_iterations = 100;
    solver.num_threads = 1;
    solver.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    if (summary.termination_type != ceres::CONVERGENCE) {
      return core::InternalError("skew refinement did not converge: " + summary.message);
    }
    camera_matrix = (cv::Mat_<double>(3, 3) << k[0], k[4], k[2], 0.0, k[1], k[3], 0.0, 0.0, 1.0);
    dist = (cv::Mat_<double>(5, 1) << k[5], k[6], k[7], k[8], k[9]);
    for (size_t v = 0; v < rvecs.size(); ++v) {
      rvecs[v] = (cv::Mat_<double>(3, 1) << poses[v][0], poses[v][1], poses[v][2]);
      tvecs[v] = (cv::Mat_<double>(3, 1) << poses[v][3], poses[v][4], poses[v][5]);
    }
  }
  result.rms_reprojection_px = rms;
  CameraIntrinsics& k = result.intrinsics;
  k.width_px = size.width;
  k.height_px = size.height;
  k.fx_px = camera_matrix.at<double>(0, 0);
  k.fy_px = camera_matrix.at<double>(1, 1);
  k.cx_px = camera_matrix.at<double>(0, 2);
  k.cy_px = camera_matrix.at<double>(1, 2);
  k.skew_px = camera_matrix.at<double>(0, 1);
  k.k1 = dist.at<double>(0);
  k.k2 = dist.at<double>(1);
  k.p1 = dist.at<double>(2);
  k.p2 = dist.at<double>(3);
  k.k3 = dist.at<double>(4);

  double total_sq = 0.0;
  size_t total_n = 0;
  for (size_t v = 0; v < accepted_index.size(); ++v) {
    const std::vector<cv::Point2d> projected =
        Project(object_points[v], rvecs[v], tvecs[v], camera_matrix, dist);
    double sum_sq = 0.0;
    for (size_t j = 0; j < projected.size(); ++j) {
      const cv::Point2d e = projected[j] - cv::Point2d(image_points[v][j]);
      sum_sq += e.dot(e);
    }
    total_sq += sum_sq;
    total_n += projected.size();
    ImageReport& report = result.images[static_cast<size_t>(accepted_index[v])];
    report.rms_reprojection_px = std::sqrt(sum_sq / static_cast<double>(projected.size()));
    for (int a = 0; a < 3; ++a) {
      report.board_rotation_rad[static_cast<size_t>(a)] = rvecs[v].at<double>(a);
      report.board_translation_m[static_cast<size_t>(a)] = tvecs[v].at<double>(a);
    }
  }
  result.rms_reprojection_px = std::sqrt(total_sq / static_cast<double>(total_n));
  return result;
}

core::Status CameraCalibrator::EstimatePose(const CheckerboardDetection& detection,
                                            const CameraIntrinsics& k, ImageReport* report) const {
  if (!detection.accepted) {
    return core::FailedPreconditionError("board rejected: " + detection.reason);
  }
  const size_t n = static_cast<size_t>(options_.board_inner_cols * options_.board_inner_rows);
  if (detection.corners_px.size() != n) {
    return core::InvalidArgumentError("detection has " +
                                      std::to_string(detection.corners_px.size()) +
                                      " corners, the board " + std::to_string(n));
  }
  std::vector<cv::Point3d> object;
  for (const auto& p : BoardPoints()) object.emplace_back(p[0], p[1], p[2]);
  // u = fx xd + skew yd + cx with yd = (v - cy) / fy: take the skew out of the pixels, then
  // the skew-free model (all OpenCV's solvePnP knows) is exact.
  std::vector<cv::Point2d> image;
  for (const auto& c : detection.corners_px) {
    image.emplace_back(c[0] - k.skew_px * (c[1] - k.cy_px) / k.fy_px, c[1]);
  }
  const cv::Matx33d camera(k.fx_px, 0.0, k.cx_px, 0.0, k.fy_px, k.cy_px, 0.0, 0.0, 1.0);
  const cv::Matx<double, 5, 1> dist(k.k1, k.k2, k.p1, k.p2, k.k3);
  cv::Vec3d rvec;
  cv::Vec3d tvec;
  if (!cv::solvePnP(object, image, camera, dist, rvec, tvec, false, cv::SOLVEPNP_ITERATIVE)) {
    return core::InternalError("solvePnP failed");
  }
  std::vector<cv::Point2d> projected;
  cv::projectPoints(object, rvec, tvec, camera, dist, projected);
  double sum_sq = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const cv::Point2d e = projected[i] - image[i];
    sum_sq += e.dot(e);
  }
  report->detection = detection;
  report->rms_reprojection_px = std::sqrt(sum_sq / static_cast<double>(n));
  for (int a = 0; a < 3; ++a) {
    report->board_rotation_rad[static_cast<size_t>(a)] = rvec[a];
    report->board_translation_m[static_cast<size_t>(a)] = tvec[a];
  }
  return core::Status::Ok();
}

}  // namespace autopilot::calibration
