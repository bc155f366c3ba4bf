#include "autopilot/calibration/imu_calibration.hpp"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <utility>

#include "autopilot/calibration/sphere_fit.hpp"
#include "checks.hpp"

namespace autopilot::calibration {
namespace {

using internal::InRange;

std::string Fmt(double v, int decimals = 4) { return internal::FormatFixed(v, decimals); }

// Running sums of a vector signal and its square, for window means and stds in O(1).
struct PrefixSums {
  explicit PrefixSums(size_t n)
      : sum(n + 1, Eigen::Vector3d::Zero()), sq(n + 1, Eigen::Vector3d::Zero()) {}
  void Set(size_t i, const Eigen::Vector3d& v) {
    sum[i + 1] = sum[i] + v;
    sq[i + 1] = sq[i] + v.cwiseProduct(v);
  }
  // Mean and std over samples [a, b).
  void Stats(size_t a, size_t b, Eigen::Vector3d* mean, Eigen::Vector3d* std) const {
    const double n = static_cast<double>(b - a);
    *mean = (sum[b] - sum[a]) / n;
    const Eigen::Vector3d var = (sq[b] - sq[a]) / n - mean->cwiseProduct(*mean);
    *std = var.cwiseMax(0.0).cwiseSqrt();
  }
  std::vector<Eigen::Vector3d> sum;
  std::vector<Eigen::Vector3d> sq;
};

// Calls `fn(a, b)` for each full-length window [a, b) starting at a sample.
template <typename Fn>
void ForEachWindow(const std::vector<ImuSample>& samples, const StillnessOptions& options,
                   size_t first, Fn fn) {
  size_t b = first;
  for (size_t a = first; a < samples.size(); ++a) {
    b = std::max(b, a);
    while (b < samples.size() && samples[b].time_s - samples[a].time_s <= options.window_s) ++b;
    const double span = samples[b - 1].time_s - samples[a].time_s;
    if (b == samples.size() && span < 0.95 * options.window_s) return;
    if (span >= 0.95 * options.window_s && static_cast<int>(b - a) >= options.min_samples) {
      if (!fn(a, b)) return;
    }
  }
}

StillInterval MakeInterval(const std::vector<ImuSample>& samples, const PrefixSums& gyro,
                           const PrefixSums& accel, size_t a, size_t b) {
  StillInterval s;
  s.start_s = samples[a].time_s;
  s.end_s = samples[b - 1].time_s;
  s.num_samples = static_cast<int>(b - a);
  gyro.Stats(a, b, &s.gyro_mean_radps, &s.gyro_std_radps);
  accel.Stats(a, b, &s.accel_mean_mps2, &s.accel_std_mps2);
  return s;
}

bool IsStill(const StillInterval& s, const StillnessOptions& o) {
  return s.gyro_std_radps.maxCoeff() <= o.max_gyro_std_radps &&
         s.accel_std_mps2.maxCoeff() <= o.max_accel_std_mps2 &&
         s.gyro_mean_radps.norm() <= o.max_gyro_rate_radps &&
         std::abs(s.accel_mean_mps2.norm() - o.gravity_mps2) <= o.max_gravity_error_mps2;
}

// | T (a - b) | - g for one position; T diagonal (3 parameters) or lower triangular (6).
template <bool kFull>
struct AccelResidual {
  AccelResidual(const Eigen::Vector3d& a, double g) : a_(a), g_(g) {}
  template <typename T>
  bool operator()(const T* const bias, const T* const t, T* residual) const {
    const T d0 = T(a_.x()) - bias[0];
    const T d1 = T(a_.y()) - bias[1];
    const T d2 = T(a_.z()) - bias[2];
    T c0;
    T c1;
    T c2;
    if constexpr (kFull) {
      c0 = t[0] * d0;
      c1 = t[1] * d0 + t[2] * d1;
      c2 = t[3] * d0 + t[4] * d1 + t[5] * d2;
    } else {
      c0 = t[0] * d0;
      c1 = t[1] * d1;
      c2 = t[2] * d2;
    }
    residual[0] = ceres::sqrt(c0 * c0 + c1 * c1 + c2 * c2) - T(g_);
    return true;
  }
  Eigen::Vector3d a_;
  double g_;
};

// | A (m - b) | - R with A symmetric: (a00 a01 a02 a11 a12 a22).
struct EllipsoidResidual {
  EllipsoidResidual(const Eigen::Vector3d& m, double r) : m_(m), r_(r) {}
  template <typename T>
  bool operator()(const T* const b, const T* const s, T* residual) const {
    const T d0 = T(m_.x()) - b[0];
    const T d1 = T(m_.y()) - b[1];
    const T d2 = T(m_.z()) - b[2];
    const T c0 = s[0] * d0 + s[1] * d1 + s[2] * d2;
    const T c1 = s[1] * d0 + s[3] * d1 + s[4] * d2;
    const T c2 = s[2] * d0 + s[4] * d1 + s[5] * d2;
    residual[0] = ceres::sqrt(c0 * c0 + c1 * c1 + c2 * c2) - T(r_);
    return true;
  }
  Eigen::Vector3d m_;
  double r_;
};

ceres::Solver::Options SolverOptions(int max_iterations) {
  ceres::Solver::Options o;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = max_iterations;
  o.function_tolerance = 1e-12;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  return o;
}

double StdOf(const std::vector<double>& v) {
  double mean = 0.0;
  for (double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double var = 0.0;
  for (double x : v) var += (x - mean) * (x - mean);
  return std::sqrt(var / static_cast<double>(v.size()));
}

}  // namespace

core::Status StillnessOptions::Validate() const {
  if (!InRange(window_s, 1e-6, 3600.0)) {
    return core::InvalidArgumentError("window_s must be in (0, 3600], got " + Fmt(window_s));
  }
  if (!InRange(max_gyro_std_radps, 1e-9, 1.0)) {
    return core::InvalidArgumentError("max_gyro_std_radps must be in (0, 1], got " +
                                      Fmt(max_gyro_std_radps));
  }
  if (!InRange(max_accel_std_mps2, 1e-9, 10.0)) {
    return core::InvalidArgumentError("max_accel_std_mps2 must be in (0, 10], got " +
                                      Fmt(max_accel_std_mps2));
  }
  if (!InRange(max_gyro_rate_radps, 1e-9, 10.0)) {
    return core::InvalidArgumentError("max_gyro_rate_radps must be in (0, 10], got " +
                                      Fmt(max_gyro_rate_radps));
  }
  if (!InRange(max_gravity_error_mps2, 1e-9, 10.0)) {
    return core::InvalidArgumentError("max_gravity_error_mps2 must be in (0, 10], got " +
                                      Fmt(max_gravity_error_mps2));
  }
  if (!InRange(gravity_mps2, 9.7, 9.9)) {
    return core::InvalidArgumentError("gravity_mps2 must be in [9.7, 9.9], got " +
                                      Fmt(gravity_mps2));
  }
  if (min_samples < 5 || min_samples > 10000000) {
    return core::InvalidArgumentError("min_samples must be in [5, 1e7], got " +
                                      std::to_string(min_samples));
  }
  return core::Status::Ok();
}

core::StatusOr<StillInterval> FindStillestWindow(const std::vector<ImuSample>& samples,
                                                 const StillnessOptions& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!samples[i].gyro_radps.allFinite() || !samples[i].accel_mps2.allFinite() ||
        !std::isfinite(samples[i].time_s) || (i > 0 && samples[i].time_s < samples[i - 1].time_s)) {
      return core::InvalidArgumentError("sample " + std::to_string(i) +
                                        " is not finite or out of time order");
    }
  }
  PrefixSums gyro(samples.size());
  PrefixSums accel(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    gyro.Set(i, samples[i].gyro_radps);
    accel.Set(i, samples[i].accel_mps2);
  }
  bool found = false;
  StillInterval best;
  ForEachWindow(samples, options, 0, [&](size_t a, size_t b) {
    const StillInterval s = MakeInterval(samples, gyro, accel, a, b);
    if (!found || s.gyro_std_radps.maxCoeff() < best.gyro_std_radps.maxCoeff()) best = s;
    found = true;
    return true;
  });
  if (!found) {
    return core::FailedPreconditionError("too few samples: no " + Fmt(options.window_s, 1) +
                                         " s window with " + std::to_string(options.min_samples) +
                                         " samples in " + std::to_string(samples.size()));
  }
  if (!IsStill(best, options)) {
    return core::FailedPreconditionError(
        "sensor not still: the stillest " + Fmt(options.window_s, 1) + " s window (" +
        Fmt(best.start_s, 2) + "-" + Fmt(best.end_s, 2) + " s) has gyro std " +
        Fmt(best.gyro_std_radps.maxCoeff()) + " rad/s (limit " + Fmt(options.max_gyro_std_radps) +
        ") and accel std " + Fmt(best.accel_std_mps2.maxCoeff(), 3) + " m/s^2 (limit " +
        Fmt(options.max_accel_std_mps2, 3) + "), mean rate " + Fmt(best.gyro_mean_radps.norm()) +
        " rad/s (limit " + Fmt(options.max_gyro_rate_radps) + "), |accel| " +
        Fmt(best.accel_mean_mps2.norm(), 3) + " m/s^2");
  }
  return best;
}

std::vector<StillInterval> FindStillWindows(const std::vector<ImuSample>& samples,
                                            const StillnessOptions& options) {
  std::vector<StillInterval> out;
  if (!options.Validate().ok()) return out;
  PrefixSums gyro(samples.size());
  PrefixSums accel(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    gyro.Set(i, samples[i].gyro_radps);
    accel.Set(i, samples[i].accel_mps2);
  }
  size_t next = 0;
  ForEachWindow(samples, options, 0, [&](size_t a, size_t b) {
    if (a < next) return true;
    const StillInterval s = MakeInterval(samples, gyro, accel, a, b);
    if (IsStill(s, options)) {
      out.push_back(s);
      next = b;
    }
    return true;
  });
  return out;
}

std::vector<Eigen::Vector3d> PositionMeans(const std::vector<StillInterval>& windows,
                                           double merge_distance_mps2) {
  std::vector<Eigen::Vector3d> means;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double count = 0.0;
  for (const auto& w : windows) {
    if (count > 0.0 && (w.accel_mean_mps2 - sum / count).norm() > merge_distance_mps2) {
      means.push_back(sum / count);
      sum.setZero();
      count = 0.0;
    }
    sum += w.accel_mean_mps2 * w.num_samples;
    count += w.num_samples;
  }
  if (count > 0.0) means.push_back(sum / count);
  return means;
}

core::StatusOr<GyroBiasResult> EstimateGyroBias(const std::vector<ImuSample>& samples,
                                                const StillnessOptions& options) {
  auto still = FindStillestWindow(samples, options);
  if (!still.ok()) return still.status();
  GyroBiasResult r;
  r.interval = *still;
  r.bias_radps = still->gyro_mean_radps;
  r.sigma_radps = still->gyro_std_radps / std::sqrt(static_cast<double>(still->num_samples));
  return r;
}

core::Status AccelCalibrator::Options::Validate() const {
  if (!InRange(gravity_mps2, 9.7, 9.9)) {
    return core::InvalidArgumentError("gravity_mps2 must be in [9.7, 9.9], got " +
                                      Fmt(gravity_mps2));
  }
  if (!InRange(min_axis_coverage_g, 1e-6, 1.0)) {
    return core::InvalidArgumentError("min_axis_coverage_g must be in (0, 1], got " +
                                      Fmt(min_axis_coverage_g));
  }
  if (max_iterations < 1 || max_iterations > 1000) {
    return core::InvalidArgumentError("max_iterations must be in [1, 1000], got " +
                                      std::to_string(max_iterations));
  }
  return core::Status::Ok();
}

core::StatusOr<AccelCalibrator> AccelCalibrator::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return AccelCalibrator(options);
}

core::StatusOr<AccelCalibrator::Result> AccelCalibrator::Fit(
    const std::vector<Eigen::Vector3d>& position_means_mps2) const {
  const bool full = options_.model == Model::kMisalignment;
  const size_t need = full ? 9 : 6;
  std::vector<Eigen::Vector3d> a;
  for (const auto& p : position_means_mps2) {
    if (p.allFinite()) a.push_back(p);
  }
  if (a.size() < need) {
    return core::FailedPreconditionError("too few positions: " + std::to_string(a.size()) +
                                         ", the " + (full ? "misalignment" : "bias-scale") +
                                         " model needs " + std::to_string(need));
  }
  const double g = options_.gravity_mps2;
  Eigen::Vector3d hi = a.front();
  Eigen::Vector3d lo = a.front();
  for (const auto& p : a) {
    hi = hi.cwiseMax(p);
    lo = lo.cwiseMin(p);
  }
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    if (hi(k) < options_.min_axis_coverage_g * g || lo(k) > -options_.min_axis_coverage_g * g) {
      return core::FailedPreconditionError(std::string("positions do not cover axis ") + names[k] +
                                           " both up and down (range " + Fmt(lo(k), 2) + " to " +
                                           Fmt(hi(k), 2) + " m/s^2, need beyond +-" +
                                           Fmt(options_.min_axis_coverage_g * g, 2) + ")");
    }
  }
  // Start: bias from the midpoints, scale from the spans.
  double bias[3];
  double t[6] = {0, 0, 0, 0, 0, 0};
  for (int k = 0; k < 3; ++k) bias[k] = 0.5 * (hi(k) + lo(k));
  const double s[3] = {2 * g / (hi(0) - lo(0)), 2 * g / (hi(1) - lo(1)), 2 * g / (hi(2) - lo(2))};
  if (full) {
    t[0] = s[0];
    t[2] = s[1];
    t[5] = s[2];
  } else {
    t[0] = s[0];
    t[1] = s[1];
    t[2] = s[2];
  }
  ceres::Problem problem;
  for (const auto& p : a) {
    if (full) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AccelResidual<true>, 1, 3, 6>(
                                   new AccelResidual<true>(p, g)),
                               nullptr, bias, t);
    } else {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AccelResidual<false>, 1, 3, 3>(
                                   new AccelResidual<false>(p, g)),
                               nullptr, bias, t);
    }
  }
  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(options_.max_iterations), &problem, &summary);
  if (summary.termination_type != ceres::CONVERGENCE) {
    return core::InternalError("accelerometer fit did not converge: " + summary.message);
  }
  Result r;
  r.num_positions = static_cast<int>(a.size());
  r.bias_mps2 = Eigen::Vector3d(bias[0], bias[1], bias[2]);
  r.transform.setZero();
  if (full) {
    r.transform << t[0], 0, 0, t[1], t[2], 0, t[3], t[4], t[5];
  } else {
    r.transform.diagonal() << t[0], t[1], t[2];
  }
  if (!(r.transform.determinant() > 0.0)) {
    return core::InternalError("accelerometer fit gave a singular or mirrored transform");
  }
  double sum_sq = 0.0;
  double raw_sq = 0.0;
  for (const auto& p : a) {
    const double e = (r.transform * (p - r.bias_mps2)).norm() - g;
    const double raw = p.norm() - g;
    sum_sq += e * e;
    raw_sq += raw * raw;
  }
  r.rms_residual_mps2 = std::sqrt(sum_sq / static_cast<double>(a.size()));
  r.raw_rms_residual_mps2 = std::sqrt(raw_sq / static_cast<double>(a.size()));
  return r;
}

core::Status EllipsoidFitter::Options::Validate() const {
  if (!InRange(huber_scale_ut, 1e-9, 1000.0)) {
    return core::InvalidArgumentError("huber_scale_ut must be in (0, 1000], got " +
                                      Fmt(huber_scale_ut));
  }
  if (min_samples < 10 || min_samples > 10000000) {
    return core::InvalidArgumentError("min_samples must be in [10, 1e7], got " +
                                      std::to_string(min_samples));
  }
  if (!InRange(min_spread_ratio, 1e-9, 1.0 - 1e-9)) {
    return core::InvalidArgumentError("min_spread_ratio must be in (0, 1), got " +
                                      Fmt(min_spread_ratio));
  }
  if (max_iterations < 1 || max_iterations > 1000) {
    return core::InvalidArgumentError("max_iterations must be in [1, 1000], got " +
                                      std::to_string(max_iterations));
  }
  if (!InRange(max_soft_iron_deviation, 1e-3, 0.9)) {
    return core::InvalidArgumentError("max_soft_iron_deviation must be in [0.001, 0.9], got " +
                                      Fmt(max_soft_iron_deviation));
  }
  if (!InRange(voxel_size_ut, 0.0, 100.0)) {
    return core::InvalidArgumentError("voxel_size_ut must be in [0, 100], got " +
                                      Fmt(voxel_size_ut));
  }
  return core::Status::Ok();
}

core::StatusOr<EllipsoidFitter> EllipsoidFitter::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return EllipsoidFitter(options);
}

core::StatusOr<EllipsoidFitter::Result> EllipsoidFitter::Fit(
    const std::vector<Eigen::Vector3d>& samples_ut) const {
  std::vector<Eigen::Vector3d> samples;
  for (const auto& p : samples_ut) {
    if (p.allFinite()) samples.push_back(p);
  }
  std::vector<Eigen::Vector3d> fitted = samples;
  if (options_.voxel_size_ut > 0.0) {
    std::map<std::array<long, 3>, std::pair<Eigen::Vector3d, int>> voxels;
    for (const auto& p : samples) {
      const std::array<long, 3> key = {std::lround(std::floor(p.x() / options_.voxel_size_ut)),
                                       std::lround(std::floor(p.y() / options_.voxel_size_ut)),
                                       std::lround(std::floor(p.z() / options_.voxel_size_ut))};
      auto [it, inserted] = voxels.try_emplace(key, Eigen::Vector3d::Zero(), 0);
      it->second.first += p;
      ++it->second.second;
    }
    fitted.clear();
    for (auto& [key, v] : voxels) fitted.push_back(v.first / v.second);
  }
  // The sphere (hard iron only) starts the ellipsoid and checks the samples' spread.
  SphereFitter::Options sphere_options;
  sphere_options.loss = SphereFitter::Loss::kHuber;
  sphere_options.loss_scale_ut = options_.huber_scale_ut;
  sphere_options.min_samples = options_.min_samples;
  sphere_options.min_spread_ratio = options_.min_spread_ratio;
  sphere_options.inlier_threshold_ut = 1000.0;
  auto sphere_fitter = SphereFitter::Create(sphere_options);
  if (!sphere_fitter.ok()) return sphere_fitter.status();
  auto sphere = sphere_fitter->Fit(fitted);
  if (!sphere.ok()) return sphere.status();

  const double radius = sphere->radius_ut;
  double b[3] = {sphere->centre_ut.x(), sphere->centre_ut.y(), sphere->centre_ut.z()};
  double s[6] = {1, 0, 0, 1, 0, 1};
  ceres::Problem problem;
  for (const auto& p : fitted) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<EllipsoidResidual, 1, 3, 6>(
                                 new EllipsoidResidual(p, radius)),
                             new ceres::HuberLoss(options_.huber_scale_ut), b, s);
  }
  // A cap of the sphere fits a family of ellipsoids: bound the soft iron near the identity (as
  // magnetometer calibrators on flight controllers do) so the fit cannot slide along it.
  const double dev = options_.max_soft_iron_deviation;
  for (int i : {0, 3, 5}) {
    problem.SetParameterLowerBound(s, i, 1.0 - dev);
    problem.SetParameterUpperBound(s, i, 1.0 + dev);
  }
  for (int i : {1, 2, 4}) {
    problem.SetParameterLowerBound(s, i, -dev);
    problem.SetParameterUpperBound(s, i, dev);
  }
  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(options_.max_iterations), &problem, &summary);
  if (summary.termination_type != ceres::CONVERGENCE) {
    return core::InternalError(
        "ellipsoid fit did not converge (samples too poorly spread over "
        "the sphere?): " +
        summary.message);
  }
  for (int i = 0; i < 6; ++i) {
    const double centre = (i == 0 || i == 3 || i == 5) ? 1.0 : 0.0;
    if (std::abs(s[i] - centre) > dev - 1e-6) {
      return core::FailedPreconditionError(
          "soft-iron term " + std::to_string(i) + " reached its bound (+-" + Fmt(dev, 2) +
          "): the samples cover too little of the sphere; turn the sensor through more "
          "orientations");
    }
  }
  Result r;
  r.num_fitted = static_cast<int>(fitted.size());
  r.hard_iron_ut = Eigen::Vector3d(b[0], b[1], b[2]);
  r.soft_iron << s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5];
  const Eigen::Vector3d ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(r.soft_iron).eigenvalues();
  if (!(ev(0) > 0.0)) {
    return core::InternalError(
        "ellipsoid fit gave a soft-iron matrix that is not positive "
        "definite (smallest eigenvalue " +
        Fmt(ev(0)) + ")");
  }
  r.field_strength_ut = radius;
  r.num_samples = static_cast<int>(samples.size());
  r.iterations = static_cast<int>(summary.iterations.size());
  std::vector<double> raw;
  std::vector<double> hard;
  std::vector<double> corrected;
  double sum_sq = 0.0;
  for (const auto& p : samples) {
    raw.push_back(p.norm());
    hard.push_back((p - sphere->centre_ut).norm());
    const double n = (r.soft_iron * (p - r.hard_iron_ut)).norm();
    corrected.push_back(n);
    sum_sq += (n - radius) * (n - radius);
  }
  r.rms_residual_ut = std::sqrt(sum_sq / static_cast<double>(samples.size()));
  r.raw_norm_std_ut = StdOf(raw);
  r.sphere_norm_std_ut = StdOf(hard);
  r.corrected_norm_std_ut = StdOf(corrected);
  return r;
}

}  // namespace autopilot::calibration
