#include "autopilot/calibration/sphere_fit.hpp"

#include <ceres/ceres.h>
#include <ceres/covariance.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <utility>

#include "checks.hpp"

namespace autopilot::calibration {
namespace {

using internal::InRange;

// Geometric residual of one sample: its distance to the sphere's surface, uT.
struct SphereResidual {
  explicit SphereResidual(const Eigen::Vector3d& sample_ut) : sample_ut_(sample_ut) {}

  template <typename T>
  bool operator()(const T* const centre, const T* const radius, T* residual) const {
    const T dx = T(sample_ut_.x()) - centre[0];
    const T dy = T(sample_ut_.y()) - centre[1];
    const T dz = T(sample_ut_.z()) - centre[2];
    residual[0] = ceres::sqrt(dx * dx + dy * dy + dz * dz) - radius[0];
    return true;
  }

  Eigen::Vector3d sample_ut_;
};

ceres::LossFunction* MakeLoss(SphereFitter::Loss loss, double scale) {
  switch (loss) {
    case SphereFitter::Loss::kTrivial:
      return nullptr;
    case SphereFitter::Loss::kHuber:
      return new ceres::HuberLoss(scale);
    case SphereFitter::Loss::kCauchy:
      return new ceres::CauchyLoss(scale);
  }
  return nullptr;
}

// Rejects samples that do not determine a sphere: spread along a line or within a plane
// (e.g. a robot that only turned in yaw draws a circle).
core::Status CheckSpread(const std::vector<Eigen::Vector3d>& samples, double min_ratio) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : samples) mean += p;
  mean /= static_cast<double>(samples.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : samples) scatter += (p - mean) * (p - mean).transpose();
  scatter /= static_cast<double>(samples.size());
  // Eigenvalues in increasing order: variances along the thinnest to the widest axis.
  const Eigen::Vector3d var = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues();
  if (!(var(2) > 1e-12)) {
    return core::InvalidArgumentError("degenerate samples: all samples coincide");
  }
  const double thin_ratio = std::sqrt(std::max(var(0), 0.0) / var(2));
  const double middle_ratio = std::sqrt(std::max(var(1), 0.0) / var(2));
  if (middle_ratio < min_ratio) {
    return core::InvalidArgumentError("degenerate samples: they lie along a line (spread ratio " +
                                      std::to_string(middle_ratio) + " < " +
                                      std::to_string(min_ratio) + ")");
  }
  if (thin_ratio < min_ratio) {
    return core::InvalidArgumentError(
        "degenerate samples: they lie in a plane (spread ratio " + std::to_string(thin_ratio) +
        " < " + std::to_string(min_ratio) + "); rotate the sensor about more than one axis");
  }
  return core::Status::Ok();
}

}  // namespace

core::Status SphereFitter::Options::Validate() const {
  if (!InRange(loss_scale_ut, 1e-9, 1000.0)) {
    return core::InvalidArgumentError("loss_scale_ut must be in (0, 1000], got " +
                                      std::to_string(loss_scale_ut));
  }
  if (!InRange(inlier_threshold_ut, 1e-9, 1000.0)) {
    return core::InvalidArgumentError("inlier_threshold_ut must be in (0, 1000], got " +
                                      std::to_string(inlier_threshold_ut));
  }
  if (min_samples < 5 || min_samples > 1000000) {
    return core::InvalidArgumentError("min_samples must be in [5, 1000000], got " +
                                      std::to_string(min_samples));
  }
  if (!InRange(min_spread_ratio, 1e-9, 1.0 - 1e-9)) {
    return core::InvalidArgumentError("min_spread_ratio must be in (0, 1), got " +
                                      std::to_string(min_spread_ratio));
  }
  if (max_iterations < 1 || max_iterations > 1000) {
    return core::InvalidArgumentError("max_iterations must be in [1, 1000], got " +
                                      std::to_string(max_iterations));
  }
  if (!InRange(function_tolerance, 1e-300, 1e-2)) {
    return core::InvalidArgumentError("function_tolerance must be in (0, 1e-2], got " +
                                      std::to_string(function_tolerance));
  }
  return core::Status::Ok();
}

core::StatusOr<SphereFitter> SphereFitter::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return SphereFitter(options);
}

core::StatusOr<SphereFitResult> SphereFitter::Fit(
    const std::vector<Eigen::Vector3d>& samples_ut) const {
  std::vector<Eigen::Vector3d> samples;
  samples.reserve(samples_ut.size());
  for (const auto& p : samples_ut) {
    if (p.allFinite()) samples.push_back(p);
  }
  if (samples.size() < static_cast<size_t>(options_.min_samples)) {
    return core::InvalidArgumentError("too few samples: " + std::to_string(samples.size()) +
                                      " finite, need " + std::to_string(options_.min_samples));
  }
  AUTOPILOT_RETURN_IF_ERROR(CheckSpread(samples, options_.min_spread_ratio));

  // Start from the centroid and the mean distance to it.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : samples) centroid += p;
  centroid /= static_cast<double>(samples.size());
  double mean_distance = 0.0;
  for (const auto& p : samples) mean_distance += (p - centroid).norm();
  mean_distance /= static_cast<double>(samples.size());
  double centre[3] = {centroid.x(), centroid.y(), centroid.z()};
  double radius = mean_distance;

  ceres::Problem problem;
  for (const auto& p : samples) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<SphereResidual, 1, 3, 1>(new SphereResidual(p)),
        MakeLoss(options_.loss, options_.loss_scale_ut), centre, &radius);
  }

  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options_.max_iterations;
  solver_options.function_tolerance = options_.function_tolerance;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  if (summary.termination_type != ceres::CONVERGENCE) {
    return core::InternalError("sphere fit did not converge: " + summary.message);
  }
  if (!(radius > 0.0) || !std::isfinite(centre[0]) || !std::isfinite(centre[1]) ||
      !std::isfinite(centre[2])) {
    return core::InternalError("sphere fit diverged: radius " + std::to_string(radius));
  }

  SphereFitResult result;
  result.centre_ut = Eigen::Vector3d(centre[0], centre[1], centre[2]);
  result.radius_ut = radius;
  result.num_samples = static_cast<int>(samples.size());
  result.iterations = static_cast<int>(summary.iterations.size());
  double sum_sq = 0.0;
  double inlier_sum_sq = 0.0;
  for (const auto& p : samples) {
    const double r = (p - result.centre_ut).norm() - radius;
    sum_sq += r * r;
    if (std::abs(r) <= options_.inlier_threshold_ut) {
      inlier_sum_sq += r * r;
      ++result.num_inliers;
    }
  }
  result.rms_residual_ut = std::sqrt(sum_sq / static_cast<double>(samples.size()));
  if (result.num_inliers > 0) {
    result.inlier_rms_residual_ut =
        std::sqrt(inlier_sum_sq / static_cast<double>(result.num_inliers));
  }

  // Ceres returns (J^T J)^-1 for unit-variance residuals; scale by the inliers' variance with
  // the four fitted parameters' degrees of freedom removed.
  ceres::Covariance::Options covariance_options;
  covariance_options.algorithm_type = ceres::DENSE_SVD;
  covariance_options.num_threads = 1;
  ceres::Covariance covariance(covariance_options);
  const std::vector<std::pair<const double*, const double*>> blocks = {{centre, centre}};
  if (!covariance.Compute(blocks, &problem)) {
    return core::InternalError("centre covariance is rank-deficient: samples too poorly spread");
  }
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> unit_covariance;
  covariance.GetCovarianceBlock(centre, centre, unit_covariance.data());
  const int dof = result.num_inliers - 4;
  const double variance_ut2 = dof > 0 ? inlier_sum_sq / static_cast<double>(dof) : 0.0;
  result.centre_covariance_ut2 = unit_covariance * variance_ut2;
  return result;
}

}  // namespace autopilot::calibration
