#include "autopilot/sim/vehicle.hpp"

#include <algorithm>
#include <cmath>

namespace autopilot::sim {

core::Status VehicleOptions::Validate() const {
  const auto in = [](double v, double lo, double hi) { return v > lo && v <= hi; };
  if (!in(wheelbase_m, 0.05, 2.0))
    return core::InvalidArgumentError("wheelbase_m must be in (0.05, 2]");
  if (!in(length_m, 0, 3) || !in(width_m, 0, 3))
    return core::InvalidArgumentError("footprint must be in (0, 3] m");
  if (!(rear_overhang_m >= 0 && rear_overhang_m < length_m)) {
    return core::InvalidArgumentError("rear_overhang_m must be in [0, length_m)");
  }
  if (!in(max_steering_rad, 0, 1.2))
    return core::InvalidArgumentError("max_steering_rad must be in (0, 1.2]");
  if (!in(steering_slew_radps, 0, 50))
    return core::InvalidArgumentError("steering_slew_radps must be in (0, 50]");
  if (!(speed_gain >= 0.5 && speed_gain <= 1.5))
    return core::InvalidArgumentError("speed_gain must be in [0.5, 1.5]");
  if (!in(max_speed_mps, 0, 10))
    return core::InvalidArgumentError("max_speed_mps must be in (0, 10]");
  if (!(motor_time_constant_s >= 0 && motor_time_constant_s <= 5)) {
    return core::InvalidArgumentError("motor_time_constant_s must be in [0, 5]");
  }
  if (!in(max_acceleration_mps2, 0, 20))
    return core::InvalidArgumentError("max_acceleration_mps2 must be in (0, 20]");
  if (!in(max_step_s, 0, 0.1)) return core::InvalidArgumentError("max_step_s must be in (0, 0.1]");
  return core::Status::Ok();
}

Vehicle::Vehicle(const VehicleOptions& options, const VehicleState& initial)
    : options_(options), state_(initial) {}

void Vehicle::Step(const VehicleCommand& command, double dt_s) {
  if (!(dt_s > 0)) return;
  const double v_cmd = std::isfinite(command.speed_mps)
                           ? std::clamp(command.speed_mps * options_.speed_gain,
                                        -options_.max_speed_mps, options_.max_speed_mps)
                           : 0.0;
  const double d_cmd =
      std::isfinite(command.steering_rad)
          ? std::clamp(command.steering_rad, -options_.max_steering_rad, options_.max_steering_rad)
          : 0.0;
  const int n = static_cast<int>(std::ceil(dt_s / options_.max_step_s));
  const double h = dt_s / n;
  VehicleState& s = state_;
  for (int i = 0; i < n; ++i) {
    // Servo: moves towards the goal at its slew rate.
    const double max_turn = options_.steering_slew_radps * h;
    s.steering_rad += std::clamp(d_cmd - s.steering_rad, -max_turn, max_turn);
    // Motor: first-order lag towards the command, bounded acceleration.
    const double tau = options_.motor_time_constant_s;
    double accel = tau > 0 ? (v_cmd - s.speed_mps) / tau : (v_cmd - s.speed_mps) / h;
    accel = std::clamp(accel, -options_.max_acceleration_mps2, options_.max_acceleration_mps2);
    const double v0 = s.speed_mps;
    double v1 = v0 + accel * h;
    if ((v_cmd - v0) * (v_cmd - v1) < 0) v1 = v_cmd;  // no overshoot past the command
    s.acceleration_mps2 = (v1 - v0) / h;
    s.speed_mps = v1;
    // Kinematic bicycle about the rear axle, exact for constant speed and curvature over h.
    const double v = 0.5 * (v0 + v1);
    const double curvature = std::tan(s.steering_rad) / options_.wheelbase_m;
    const double dyaw = v * curvature * h;
    if (std::abs(dyaw) < 1e-9) {
      s.x_m += v * h * std::cos(s.yaw_rad + 0.5 * dyaw);
      s.y_m += v * h * std::sin(s.yaw_rad + 0.5 * dyaw);
    } else {
      const double r = 1.0 / curvature;
      s.x_m += r * (std::sin(s.yaw_rad + dyaw) - std::sin(s.yaw_rad));
      s.y_m -= r * (std::cos(s.yaw_rad + dyaw) - std::cos(s.yaw_rad));
    }
    s.yaw_rad = std::remainder(s.yaw_rad + dyaw, 2.0 * M_PI);
    s.yaw_rate_radps = v * curvature;
  }
}

void Vehicle::FootprintCentre(double* x_m, double* y_m) const {
  const double ahead = 0.5 * options_.length_m - options_.rear_overhang_m;
  *x_m = state_.x_m + ahead * std::cos(state_.yaw_rad);
  *y_m = state_.y_m + ahead * std::sin(state_.yaw_rad);
}

}  // namespace autopilot::sim
