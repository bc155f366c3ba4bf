#include "autopilot/estimation/odom_frame.hpp"

#include <cmath>

namespace autopilot::estimation {
namespace {

double Wrap(double a) {
  a = std::remainder(a, 2.0 * M_PI);
  return a <= -M_PI ? a + 2.0 * M_PI : a;
}

}  // namespace

const OdomPose& OdomFrame::Update(std::int64_t t_us, double speed_mps, double yaw_rate_radps) {
  if (!started_) {
    started_ = true;
    last_t_us_ = t_us;
    return pose_;
  }
  const double dt = static_cast<double>(t_us - last_t_us_) * 1e-6;
  if (!(dt > 0.0) || !std::isfinite(speed_mps) || !std::isfinite(yaw_rate_radps)) {
    ++skipped_;
    return pose_;
  }
  last_t_us_ = t_us;
  if (dt > max_step_s_) {
    ++skipped_;
    return pose_;
  }
  const double dyaw = yaw_rate_radps * dt;
  const double s = speed_mps * dt;
  const double c0 = std::cos(pose_.yaw_rad);
  const double s0 = std::sin(pose_.yaw_rad);
  // Chord of the arc in the start heading's frame: forward s*sinc(dyaw), left s*(1-cos)/dyaw.
  double fwd = s;
  double left = 0.5 * s * dyaw;
  if (std::abs(dyaw) > 1e-9) {
    fwd = s * std::sin(dyaw) / dyaw;
    left = s * (1.0 - std::cos(dyaw)) / dyaw;
  }
  pose_.x_m += c0 * fwd - s0 * left;
  pose_.y_m += s0 * fwd + c0 * left;
  pose_.yaw_rad = Wrap(pose_.yaw_rad + dyaw);
  return pose_;
}

Point2 TransferPoint(const OdomPose& a_in, const OdomPose& a_out, const Point2& b) {
  const double d = a_out.yaw_rad - a_in.yaw_rad;
  const double c = std::cos(d);
  const double s = std::sin(d);
  const double dx = b.x_m - a_in.x_m;
  const double dy = b.y_m - a_in.y_m;
  return {a_out.x_m + c * dx - s * dy, a_out.y_m + s * dx + c * dy};
}

}  // namespace autopilot::estimation
