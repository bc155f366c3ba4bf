// The filter's models: the motion model (with and without the gyro), the relative-pose, GNSS and
// velocity measurement models with their Jacobians, and the chi-square quantile of the gates.

#include <cmath>

#include "robot_ekf_internal.hpp"

namespace autopilot::estimation {
namespace ekf_internal {
namespace {

// Chi-square CDF for 1, 2 and 3 degrees of freedom (closed forms).
double ChiSquareCdf(double x, int dof) {
  if (x <= 0.0) return 0.0;
  switch (dof) {
    case 1:
      return std::erf(std::sqrt(x / 2.0));
    case 2:
      return 1.0 - std::exp(-x / 2.0);
    default:
      return std::erf(std::sqrt(x / 2.0)) - std::sqrt(2.0 * x / kPi) * std::exp(-x / 2.0);
  }
}

}  // namespace

// Inverse of ChiSquareCdf by bisection.
double ChiSquareQuantile(double p, int dof) {
  double lo = 0.0, hi = 1000.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (ChiSquareCdf(mid, dof) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace ekf_internal

using namespace ekf_internal;

namespace {

// sin(a)/a and (1 - cos(a))/a with their derivatives, stable near a = 0.
void ArcTerms(double a, double& s, double& c, double& ds, double& dc) {
  if (std::abs(a) < 1e-4) {
    const double a2 = a * a;
    s = 1.0 - a2 / 6.0;
    c = a / 2.0 - a * a2 / 24.0;
    ds = -a / 3.0;
    dc = 0.5 - a2 / 8.0;
    return;
  }
  s = std::sin(a) / a;
  c = (1.0 - std::cos(a)) / a;
  ds = (std::cos(a) * a - std::sin(a)) / (a * a);
  dc = (std::sin(a) * a - (1.0 - std::cos(a))) / (a * a);
}

}  // namespace

Vector6 RobotEkf::Motion(const Vector6& s, double gyro_z_radps, double dt_s) {
  const double w = gyro_z_radps - s(kB);
  const double th = s(kYaw) + 0.5 * w * dt_s;
  Vector6 n = s;
  n(kX) += s(kV) * dt_s * std::cos(th);
  n(kY) += s(kV) * dt_s * std::sin(th);
  n(kYaw) = WrapAngleRad(s(kYaw) + w * dt_s);
  n(kR) = w;
  return n;
}

Vector6 RobotEkf::MotionWithoutGyro(const Vector6& s, double dt_s) {
  const double w = s(kR);
  const double th = s(kYaw) + 0.5 * w * dt_s;
  Vector6 n = s;
  n(kX) += s(kV) * dt_s * std::cos(th);
  n(kY) += s(kV) * dt_s * std::sin(th);
  n(kYaw) = WrapAngleRad(s(kYaw) + w * dt_s);
  return n;
}

Matrix6 RobotEkf::MotionWithoutGyroJacobian(const Vector6& s, double dt_s) {
  const double w = s(kR);
  const double th = s(kYaw) + 0.5 * w * dt_s;
  const double c = std::cos(th), sn = std::sin(th);
  Matrix6 f = Matrix6::Identity();
  f(kX, kYaw) = -s(kV) * dt_s * sn;
  f(kX, kV) = dt_s * c;
  f(kX, kR) = -s(kV) * dt_s * sn * 0.5 * dt_s;
  f(kY, kYaw) = s(kV) * dt_s * c;
  f(kY, kV) = dt_s * sn;
  f(kY, kR) = s(kV) * dt_s * c * 0.5 * dt_s;
  f(kYaw, kR) = dt_s;
  return f;
}

Matrix6 RobotEkf::MotionJacobian(const Vector6& s, double gyro_z_radps, double dt_s) {
  const double w = gyro_z_radps - s(kB);
  const double th = s(kYaw) + 0.5 * w * dt_s;
  const double c = std::cos(th), sn = std::sin(th);
  Matrix6 f = Matrix6::Identity();
  f(kX, kYaw) = -s(kV) * dt_s * sn;
  f(kX, kV) = dt_s * c;
  f(kX, kB) = s(kV) * dt_s * sn * 0.5 * dt_s;
  f(kY, kYaw) = s(kV) * dt_s * c;
  f(kY, kV) = dt_s * sn;
  f(kY, kB) = -s(kV) * dt_s * c * 0.5 * dt_s;
  f(kYaw, kB) = -dt_s;
  f(kR, kR) = 0.0;
  f(kR, kB) = -1.0;
  return f;
}

Eigen::Vector3d RobotEkf::RelativeModel(const Vector6& s, double T_s) {
  // Constant speed v and yaw rate r over T: an arc, Eq. of the unicycle integrated exactly.
  const double a = s(kR) * T_s;
  double sa, ca, dsa, dca;
  ArcTerms(a, sa, ca, dsa, dca);
  return {s(kV) * T_s * sa, s(kV) * T_s * ca, a};
}

Eigen::Matrix<double, 3, 6> RobotEkf::RelativeJacobian(const Vector6& s, double T_s) {
  const double a = s(kR) * T_s;
  double sa, ca, dsa, dca;
  ArcTerms(a, sa, ca, dsa, dca);
  Eigen::Matrix<double, 3, 6> j = Eigen::Matrix<double, 3, 6>::Zero();
  j(0, kV) = T_s * sa;
  j(0, kR) = s(kV) * T_s * dsa * T_s;
  j(1, kV) = T_s * ca;
  j(1, kR) = s(kV) * T_s * dca * T_s;
  j(2, kR) = T_s;
  return j;
}

Eigen::Vector2d RobotEkf::GnssPositionModel(const Vector6& s, double ax, double ay) {
  const double c = std::cos(s(kYaw)), sn = std::sin(s(kYaw));
  return {s(kX) + c * ax - sn * ay, s(kY) + sn * ax + c * ay};
}

Eigen::Matrix<double, 2, 6> RobotEkf::GnssPositionJacobian(const Vector6& s, double ax, double ay) {
  const double c = std::cos(s(kYaw)), sn = std::sin(s(kYaw));
  Eigen::Matrix<double, 2, 6> j = Eigen::Matrix<double, 2, 6>::Zero();
  j(0, kX) = 1.0;
  j(1, kY) = 1.0;
  j(0, kYaw) = -sn * ax - c * ay;
  j(1, kYaw) = c * ax - sn * ay;
  return j;
}

Eigen::Vector2d RobotEkf::VelocityModel(const Vector6& s) {
  return {s(kV) * std::cos(s(kYaw)), s(kV) * std::sin(s(kYaw))};
}

Eigen::Matrix<double, 2, 6> RobotEkf::VelocityJacobian(const Vector6& s) {
  Eigen::Matrix<double, 2, 6> j = Eigen::Matrix<double, 2, 6>::Zero();
  const double c = std::cos(s(kYaw)), sn = std::sin(s(kYaw));
  j(0, kYaw) = -s(kV) * sn;
  j(0, kV) = c;
  j(1, kYaw) = s(kV) * c;
  j(1, kV) = sn;
  return j;
}
}  // namespace autopilot::estimation
