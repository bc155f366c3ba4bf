#pragma once
// The simulated vehicle: a kinematic bicycle model of the 1:10 Ackermann chassis with the
// steering servo's slew rate and limits and the drive motor's speed lag and acceleration limit.
// Frames: pose of base_link (the rear-axle centre, REP 103: x forward, y left) in the map (ENU)
// frame; yaw counter-clockwise from east. Units SI: m, rad, s, m/s.
// Thread-safety: a value type; one owner steps it.
// Edges: commands beyond the limits are clamped; a non-finite command is treated as zero.

#include "autopilot/core/status.hpp"

namespace autopilot::sim {

struct VehicleOptions {
  double wheelbase_m = 0.26;            // rear to front axle, (0.05, 2]
  double length_m = 0.45;               // footprint, (0, 3]
  double width_m = 0.34;                // footprint, (0, 3]
  double rear_overhang_m = 0.095;       // footprint behind the rear axle, [0, length_m)
  double max_steering_rad = 0.45;       // front-wheel angle limit, (0, 1.2]
  double steering_slew_radps = 3.0;     // servo slew rate at the wheels, (0, 50]
  double max_speed_mps = 1.5;           // (0, 10]
  double motor_time_constant_s = 0.25;  // first-order lag of the speed, [0, 5]
  double max_acceleration_mps2 = 1.5;   // (0, 20]
  // The motor's steady speed per commanded speed (battery charge, load, tyres): the speed the
  // duty is meant to give is not the speed it gives, [0.5, 1.5].
  double speed_gain = 1.0;
  double max_step_s = 0.005;  // integration sub-step, (0, 0.1]
  core::Status Validate() const;
};

struct VehicleState {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double speed_mps = 0.0;     // signed, along base_link x
  double steering_rad = 0.0;  // front-wheel angle, positive left
  double yaw_rate_radps = 0.0;
  double acceleration_mps2 = 0.0;  // longitudinal, for the IMU model
};

struct VehicleCommand {
  double speed_mps = 0.0;
  double steering_rad = 0.0;
};

class Vehicle {
 public:
  explicit Vehicle(const VehicleOptions& options, const VehicleState& initial = {});
  // Advances `dt_s` (>= 0) under `command`.
  void Step(const VehicleCommand& command, double dt_s);
  const VehicleState& state() const { return state_; }
  const VehicleOptions& options() const { return options_; }
  void set_state(const VehicleState& s) { state_ = s; }
  // Centre of the footprint rectangle in the map frame.
  void FootprintCentre(double* x_m, double* y_m) const;

 private:
  VehicleOptions options_;
  VehicleState state_;
};

}  // namespace autopilot::sim
