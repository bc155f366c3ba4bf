#include "autopilot/estimation/landmark_ekf.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <utility>

#include "autopilot/core/angles.hpp"

namespace autopilot::estimation {
namespace {

bool InRange(double v, double lo_exclusive, double hi_inclusive) {
  return std::isfinite(v) && v > lo_exclusive && v <= hi_inclusive;
}

}  // namespace

core::Status LandmarkEkf::Options::Validate() const {
  if (!std::isfinite(lidar_offset_m) || lidar_offset_m < 0.0 || lidar_offset_m > 10.0) {
    return core::InvalidArgumentError("lidar_offset_m must be in [0, 10]");
  }
  if (!InRange(v_var, 0.0, 1e3)) return core::InvalidArgumentError("v_var must be in (0, 1e3]");
  if (!InRange(om_var, 0.0, 1e3)) return core::InvalidArgumentError("om_var must be in (0, 1e3]");
  if (!InRange(r_var, 0.0, 1e3)) return core::InvalidArgumentError("r_var must be in (0, 1e3]");
  if (!InRange(b_var, 0.0, 10.0)) return core::InvalidArgumentError("b_var must be in (0, 10]");
  if (!InRange(max_dt_s, 0.0, 1e3)) {
    return core::InvalidArgumentError("max_dt_s must be in (0, 1e3]");
  }
  if (!InRange(min_range_m, 0.0, 1.0)) {
    return core::InvalidArgumentError("min_range_m must be in (0, 1]");
  }
  return core::Status::Ok();
}

LandmarkEkf::LandmarkEkf(const Options& options, std::vector<LandmarkXy> landmarks,
                         const State& initial, const Covariance& initial_covariance)
    : options_(options),
      landmarks_(std::move(landmarks)),
      state_(initial),
      covariance_(0.5 * (initial_covariance + initial_covariance.transpose())) {
  state_(2) = WrapAngle(state_(2));
}

double LandmarkEkf::WrapAngle(double angle_rad) { return core::WrapAngleRad(angle_rad); }

LandmarkEkf::State LandmarkEkf::Motion(const State& s, double v_mps, double om_radps, double dt_s) {
  State out;
  out << s(0) + dt_s * v_mps * std::cos(s(2)), s(1) + dt_s * v_mps * std::sin(s(2)),
      WrapAngle(s(2) + dt_s * om_radps);
  return out;
}

Eigen::Matrix3d LandmarkEkf::MotionJacobianState(const State& s, double v_mps, double dt_s) {
  Eigen::Matrix3d f = Eigen::Matrix3d::Identity();
  f(0, 2) = -dt_s * v_mps * std::sin(s(2));
  f(1, 2) = dt_s * v_mps * std::cos(s(2));
  return f;
}

Eigen::Matrix<double, 3, 2> LandmarkEkf::MotionJacobianInput(const State& s, double dt_s) {
  Eigen::Matrix<double, 3, 2> l = Eigen::Matrix<double, 3, 2>::Zero();
  l(0, 0) = dt_s * std::cos(s(2));
  l(1, 0) = dt_s * std::sin(s(2));
  l(2, 1) = dt_s;
  return l;
}

Eigen::Vector2d LandmarkEkf::Measure(const State& s, const LandmarkXy& l, double lidar_offset_m) {
  const double dx = l.x_m - s(0) - lidar_offset_m * std::cos(s(2));
  const double dy = l.y_m - s(1) - lidar_offset_m * std::sin(s(2));
  return {std::hypot(dx, dy), WrapAngle(std::atan2(dy, dx) - s(2))};
}

Eigen::Matrix<double, 2, 3> LandmarkEkf::MeasureJacobian(const State& s, const LandmarkXy& l,
                                                         double lidar_offset_m) {
  const double c = std::cos(s(2));
  const double sn = std::sin(s(2));
  const double d = lidar_offset_m;
  const double dx = l.x_m - s(0) - d * c;
  const double dy = l.y_m - s(1) - d * sn;
  const double q = dx * dx + dy * dy;
  const double r = std::sqrt(q);
  Eigen::Matrix<double, 2, 3> h;
  h(0, 0) = -dx / r;
  h(0, 1) = -dy / r;
  h(0, 2) = d * (dx * sn - dy * c) / r;
  h(1, 0) = dy / q;
  h(1, 1) = -dx / q;
  h(1, 2) = -d * (dx * c + dy * sn) / q - 1.0;
  return h;
}

bool LandmarkEkf::Predict(double v_mps, double om_radps, double dt_s) {
  if (!std::isfinite(v_mps) || !std::isfinite(om_radps) || !std::isfinite(dt_s) || dt_s < 0.0 ||
      dt_s > options_.max_dt_s) {
    ++counters_.predictions_skipped;
    return false;
  }
  const Eigen::Matrix3d f = MotionJacobianState(state_, v_mps, dt_s);
  const Eigen::Matrix<double, 3, 2> l = MotionJacobianInput(state_, dt_s);
  const Eigen::Vector2d input_var(options_.v_var, options_.om_var);
  state_ = Motion(state_, v_mps, om_radps, dt_s);
  covariance_ = f * covariance_ * f.transpose() + l * input_var.asDiagonal() * l.transpose();
  covariance_ = 0.5 * (covariance_ + covariance_.transpose());
  ++counters_.predictions;
  return true;
}

bool LandmarkEkf::UpdateRangeBearing(int landmark_index, double range_m, double bearing_rad) {
  if (landmark_index < 0 || static_cast<size_t>(landmark_index) >= landmarks_.size() ||
      !std::isfinite(range_m) || range_m <= 0.0 || !std::isfinite(bearing_rad)) {
    ++counters_.updates_skipped;
    return false;
  }
  const LandmarkXy& lm = landmarks_[static_cast<size_t>(landmark_index)];
  const Eigen::Vector2d predicted = Measure(state_, lm, options_.lidar_offset_m);
  if (!(predicted(0) >= options_.min_range_m)) {
    ++counters_.updates_skipped;
    return false;
  }
  const Eigen::Matrix<double, 2, 3> h = MeasureJacobian(state_, lm, options_.lidar_offset_m);
  Eigen::Vector2d innovation(range_m - predicted(0), WrapAngle(bearing_rad - predicted(1)));
  const Eigen::Matrix2d r_noise = Eigen::Vector2d(options_.r_var, options_.b_var).asDiagonal();
  const Eigen::Matrix2d s_cov = h * covariance_ * h.transpose() + r_noise;
  const Eigen::LDLT<Eigen::Matrix2d> s_ldlt(s_cov);
  if (s_ldlt.info() != Eigen::Success) {
    ++counters_.updates_skipped;
    return false;
  }
  const Eigen::Matrix<double, 3, 2> k =
      s_ldlt.solve(h * covariance_.transpose()).transpose();  // P H^T S^-1 (P, S symmetric).
  state_ += k * innovation;
  state_(2) = WrapAngle(state_(2));
  // Joseph form keeps the covariance symmetric positive definite under rounding.
  const Eigen::Matrix3d i_kh = Eigen::Matrix3d::Identity() - k * h;
  covariance_ = i_kh * covariance_ * i_kh.transpose() + k * r_noise * k.transpose();
  covariance_ = 0.5 * (covariance_ + covariance_.transpose());
  ++counters_.updates;
  return true;
}

}  // namespace autopilot::estimation
