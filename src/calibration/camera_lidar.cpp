#include "autopilot/calibration/camera_lidar.hpp"

#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "checks.hpp"

namespace autopilot::calibration {
namespace {

using internal::InRange;

std::string Fmt(double v, int decimals = 3) { return internal::FormatFixed(v, decimals); }

// The board plane in the camera frame, in Hesse form: unit normal and distance, n . x = d.
struct Plane {
  Eigen::Vector3d normal;
  double distance_m;
};

// The board plane's normal scaled to its distance from the camera, so that N . x = |N|^2. The
// thesis writes N = -R3 (R3^T t) with (R, t) taken the other way round (the camera's pose in the
// board's frame); with the board's pose in the camera frame (R3 = its normal, t = its origin)
// the same vector is N = R3 (R3^T t): the sign flips with the direction of the transform.
Plane BoardPlane(const BoardObservation& o) {
  const Eigen::Vector3d r3 = o.camera_from_board_rotation.col(2);
  const Eigen::Vector3d n_scaled = r3 * r3.dot(o.camera_from_board_translation_m);
  const double d = n_scaled.norm();
  return {n_scaled / d, d};
}

// Point-to-plane distance of one lidar point after camera_from_lidar, m.
struct PlaneResidual {
  PlaneResidual(const Eigen::Vector2d& point_m, const Plane& plane)
      : point_m_(point_m), plane_(plane) {}

  template <typename T>
  bool operator()(const T* const angle_axis, const T* const translation, T* residual) const {
    const T p[3] = {T(point_m_.x()), T(point_m_.y()), T(0.0)};
    T q[3];
    ceres::AngleAxisRotatePoint(angle_axis, p, q);
    residual[0] = T(plane_.normal.x()) * (q[0] + translation[0]) +
                  T(plane_.normal.y()) * (q[1] + translation[1]) +
                  T(plane_.normal.z()) * (q[2] + translation[2]) - T(plane_.distance_m);
    return true;
  }

  Eigen::Vector2d point_m_;
  Plane plane_;
};

// Nearest rotation (Frobenius) to `m`.
Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// Total-least-squares line through `points`: returns distances of each point to it.
std::vector<double> LineDistances(const std::vector<Eigen::Vector2d>& points) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
  const Eigen::Vector2d normal =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(scatter).eigenvectors().col(0);
  std::vector<double> d;
  for (const auto& p : points) d.push_back(std::abs(normal.dot(p - mean)));
  return d;
}

}  // namespace

core::Status CameraLidarCalibrator::Options::Validate() const {
  if (!InRange(min_angle_rad, -M_PI, M_PI) || !InRange(max_angle_rad, -M_PI, M_PI) ||
      !(max_angle_rad > min_angle_rad)) {
    return core::InvalidArgumentError("angle window must satisfy -pi <= min_angle_rad (" +
                                      Fmt(min_angle_rad) + ") < max_angle_rad (" +
                                      Fmt(max_angle_rad) + ") <= pi");
  }
  if (!InRange(min_range_m, 0.0, 100.0) || !InRange(max_range_m, 0.0, 100.0) ||
      !(max_range_m > min_range_m)) {
    return core::InvalidArgumentError("range window must satisfy 0 <= min_range_m (" +
                                      Fmt(min_range_m) + ") < max_range_m (" + Fmt(max_range_m) +
                                      ") <= 100");
  }
  if (!InRange(max_point_gap_m, 1e-6, 5.0)) {
    return core::InvalidArgumentError("max_point_gap_m must be in (0, 5], got " +
                                      Fmt(max_point_gap_m));
  }
  if (!InRange(max_line_distance_m, 1e-6, 1.0)) {
    return core::InvalidArgumentError("max_line_distance_m must be in (0, 1], got " +
                                      Fmt(max_line_distance_m));
  }
  if (min_points_per_pose < 3 || min_points_per_pose > 100000) {
    return core::InvalidArgumentError("min_points_per_pose must be in [3, 100000], got " +
                                      std::to_string(min_points_per_pose));
  }
  if (min_poses < 5 || min_poses > 10000) {
    return core::InvalidArgumentError("min_poses must be in [5, 10000], got " +
                                      std::to_string(min_poses));
  }
  if (!InRange(min_normal_spread, 1e-9, 1.0 - 1e-9)) {
    return core::InvalidArgumentError("min_normal_spread must be in (0, 1), got " +
                                      Fmt(min_normal_spread));
  }
  if (!InRange(huber_scale_m, 1e-9, 1.0)) {
    return core::InvalidArgumentError("huber_scale_m must be in (0, 1], got " + Fmt(huber_scale_m));
  }
  if (max_iterations < 1 || max_iterations > 1000) {
    return core::InvalidArgumentError("max_iterations must be in [1, 1000], got " +
                                      std::to_string(max_iterations));
  }
  return core::Status::Ok();
}

core::StatusOr<CameraLidarCalibrator> CameraLidarCalibrator::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return CameraLidarCalibrator(options);
}

core::StatusOr<std::vector<Eigen::Vector2d>> CameraLidarCalibrator::SegmentBoard(
    const std::vector<LidarReturn>& scan) const {
  std::vector<LidarReturn> window;
  for (const auto& r : scan) {
    if (!std::isfinite(r.range_m) || !std::isfinite(r.angle_rad) || r.range_m <= 0.0) continue;
    const double a = std::remainder(r.angle_rad, 2.0 * M_PI);
    if (a < options_.min_angle_rad || a > options_.max_angle_rad) continue;
    if (r.range_m < options_.min_range_m || r.range_m > options_.max_range_m) continue;
    window.push_back({a, r.range_m});
  }
  std::sort(window.begin(), window.end(),
            [](const LidarReturn& a, const LidarReturn& b) { return a.angle_rad < b.angle_rad; });
  // Split at gaps; the longest run of points is the board.
  std::vector<Eigen::Vector2d> best;
  std::vector<Eigen::Vector2d> run;
  auto close_run = [&] {
    if (run.size() > best.size()) best = run;
    run.clear();
  };
  for (const auto& r : window) {
    const Eigen::Vector2d p(r.range_m * std::cos(r.angle_rad), r.range_m * std::sin(r.angle_rad));
    if (!run.empty() && (p - run.back()).norm() > options_.max_point_gap_m) close_run();
    run.push_back(p);
  }
  close_run();
  const auto too_few = [&](size_t n, const char* where) {
    return core::FailedPreconditionError(std::to_string(n) + " points " + where + ", need " +
                                         std::to_string(options_.min_points_per_pose));
  };
  if (best.size() < static_cast<size_t>(options_.min_points_per_pose)) {
    return too_few(best.size(), "on the board segment in the window");
  }
  // Two passes of line fitting with the outliers (board edges, mixed pixels) removed.
  for (int pass = 0; pass < 2; ++pass) {
    const std::vector<double> d = LineDistances(best);
    std::vector<Eigen::Vector2d> kept;
    for (size_t i = 0; i < best.size(); ++i) {
      if (d[i] <= options_.max_line_distance_m) kept.push_back(best[i]);
    }
    best = std::move(kept);
    if (best.size() < static_cast<size_t>(options_.min_points_per_pose)) {
      return too_few(best.size(), "within max_line_distance_m of the board's line");
    }
  }
  return best;
}

core::StatusOr<CameraLidarCalibration> CameraLidarCalibrator::Calibrate(
    const std::vector<BoardObservation>& observations) const {
  CameraLidarCalibration result;
  std::vector<Plane> planes;
  std::vector<std::vector<Eigen::Vector2d>> points;
  std::vector<int> used_index;
  for (size_t i = 0; i < observations.size(); ++i) {
    PoseReport report;
    report.index = static_cast<int>(i);
    const BoardObservation& o = observations[i];
    const Eigen::Matrix3d& r = o.camera_from_board_rotation;
    if (!r.allFinite() || !o.camera_from_board_translation_m.allFinite() ||
        std::abs(r.determinant() - 1.0) > 1e-3 ||
        !(r.transpose() * r).isApprox(Eigen::Matrix3d::Identity(), 1e-3)) {
      report.reason = "board rotation is not a rotation matrix";
    } else {
      const Plane plane = BoardPlane(o);
      if (!(plane.distance_m > 1e-3)) {
        report.reason = "board plane passes through the camera centre";
      } else {
        auto seg = SegmentBoard(o.scan);
        if (!seg.ok()) {
          report.reason = seg.status().message();
        } else {
          report.used = true;
          report.num_board_points = static_cast<int>(seg->size());
          planes.push_back(plane);
          points.push_back(std::move(seg).value());
          used_index.push_back(static_cast<int>(i));
        }
      }
    }
    result.poses.push_back(report);
  }
  result.num_poses_used = static_cast<int>(planes.size());
  if (result.num_poses_used < options_.min_poses) {
    std::string reasons;
    for (const auto& p : result.poses) {
      if (!p.used && reasons.size() < 400) {
        reasons += "; pose " + std::to_string(p.index) + ": " + p.reason;
      }
    }
    return core::FailedPreconditionError("too few poses: " + std::to_string(result.num_poses_used) +
                                         " of " + std::to_string(observations.size()) +
                                         " usable, need " + std::to_string(options_.min_poses) +
                                         reasons);
  }

  // All boards parallel (or turned about one axis only) leave part of H unobservable.
  // Singular values of the stacked unit normals are the square roots of their scatter's
  // eigenvalues (increasing order).
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Plane& plane : planes) scatter += plane.normal * plane.normal.transpose();
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues();
  result.normal_spread = std::sqrt(std::max(ev(0), 0.0) / ev(2));
  if (result.normal_spread < options_.min_normal_spread) {
    return core::FailedPreconditionError(
        "degenerate board poses: their normals do not span 3D (spread " +
        Fmt(result.normal_spread) + " < " + Fmt(options_.min_normal_spread) +
        "; boards parallel or turned about one axis only): tilt the board about both of its "
        "axes");
  }

  // Linear least squares for H from n . H p = |N| (each equation scaled by 1/|N|).
  size_t rows = 0;
  for (const auto& p : points) rows += p.size();
  Eigen::MatrixXd a(static_cast<Eigen::Index>(rows), 9);
  Eigen::VectorXd b(static_cast<Eigen::Index>(rows));
  Eigen::Index row = 0;
  for (size_t k = 0; k < planes.size(); ++k) {
    for (const auto& p : points[k]) {
      const Eigen::Vector3d ph(p.x(), p.y(), 1.0);
      for (int j = 0; j < 3; ++j) {
        for (int i = 0; i < 3; ++i) a(row, 3 * j + i) = planes[k].normal(i) * ph(j);
      }
      b(row) = planes[k].distance_m;
      ++row;
    }
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::Matrix<double, 9, 1> s = svd.singularValues();
  if (!(s(8) > 1e-9 * s(0))) {
    return core::FailedPreconditionError("linear system for H is rank-deficient (condition " +
                                         Fmt(s(0) / std::max(s(8), 1e-300), 1) + ")");
  }
  const Eigen::VectorXd h = svd.solve(b);
  Eigen::Matrix3d hm;
  for (int j = 0; j < 3; ++j) hm.col(j) = h.segment<3>(3 * j);
  // phi from the first two columns (r3 = r1 x r2), delta is the third.
  Eigen::Matrix3d phi;
  phi.col(0) = hm.col(0);
  phi.col(1) = hm.col(1);
  phi.col(2) = hm.col(0).cross(hm.col(1));
  phi = ProjectToRotation(phi);
  result.linear_camera_from_lidar.linear() = phi;
  result.linear_camera_from_lidar.translation() = hm.col(2);

  // Levenberg-Marquardt over the 6-DoF transform with a Huber loss.
  double angle_axis[3];
  double translation[3] = {hm(0, 2), hm(1, 2), hm(2, 2)};
  ceres::RotationMatrixToAngleAxis(phi.data(), angle_axis);  // Eigen is column-major
  ceres::Problem problem;
  for (size_t k = 0; k < planes.size(); ++k) {
    for (const auto& p : points[k]) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<PlaneResidual, 1, 3, 3>(new PlaneResidual(p, planes[k])),
          new ceres::HuberLoss(options_.huber_scale_m), angle_axis, translation);
    }
  }
  ceres::Solver::Options solver_options;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options_.max_iterations;
  solver_options.function_tolerance = 1e-12;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  if (summary.termination_type != ceres::CONVERGENCE) {
    return core::InternalError("camera-lidar refinement did not converge: " + summary.message);
  }
  result.iterations = static_cast<int>(summary.iterations.size());
  Eigen::Matrix3d rotation;
  ceres::AngleAxisToRotationMatrix(angle_axis, rotation.data());
  result.camera_from_lidar = Eigen::Isometry3d::Identity();
  result.camera_from_lidar.linear() = rotation;
  result.camera_from_lidar.translation() =
      Eigen::Vector3d(translation[0], translation[1], translation[2]);

  double sum_sq = 0.0;
  for (size_t k = 0; k < planes.size(); ++k) {
    double pose_sq = 0.0;
    for (const auto& p : points[k]) {
      const Eigen::Vector3d q = result.camera_from_lidar * Eigen::Vector3d(p.x(), p.y(), 0.0);
      const double e = planes[k].normal.dot(q) - planes[k].distance_m;
      pose_sq += e * e;
    }
    sum_sq += pose_sq;
    PoseReport& report = result.poses[static_cast<size_t>(used_index[k])];
    report.rms_plane_distance_m = std::sqrt(pose_sq / static_cast<double>(points[k].size()));
  }
  result.num_points = static_cast<int>(rows);
  result.rms_plane_distance_m = std::sqrt(sum_sq / static_cast<double>(rows));

  ceres::Covariance::Options covariance_options;
  covariance_options.algorithm_type = ceres::DENSE_SVD;
  covariance_options.num_threads = 1;
  ceres::Covariance covariance(covariance_options);
  const std::vector<const double*> blocks = {angle_axis, translation};
  if (!covariance.Compute(blocks, &problem)) {
    return core::InternalError("transform covariance is rank-deficient: poses too similar");
  }
  Eigen::Matrix<double, 6, 6, Eigen::RowMajor> unit;
  covariance.GetCovarianceMatrix(blocks, unit.data());
  const double dof = static_cast<double>(rows) - 6.0;
  result.covariance = unit * (dof > 0.0 ? sum_sq / dof : 0.0);
  return result;
}

}  // namespace autopilot::calibration
