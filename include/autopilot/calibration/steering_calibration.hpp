#pragma once
// Steering and drive calibration from a logged manoeuvre: servo ticks <-> front-wheel angle
// (centre and per-side gain, the limits seen) and drive PWM duty <-> steady speed (deadband and
// gain per direction), by least squares over the steady parts of the log.
//
// Model: the wheel angle comes from the kinematic bicycle at steady state,
// delta = atan(wheelbase * yaw_rate / speed) (REP 103: positive left); the servo map is the
// firmware's piecewise-linear one, delta = (ticks - centre) / ticks_per_rad_left on the left side
// and / ticks_per_rad_right on the right, solved for a common centre (golden-section search on
// the centre, closed-form gains). The drive map is speed = gain (duty - deadband) beyond the
// deadband (a line through the moving samples, its zero crossing the deadband).
// Units: time s, servo position ticks (MX-28, 0..4095), duty permille (-1000..1000), speed m/s
// along base_link x, yaw rate rad/s (gyro z), angles rad (mrad in the firmware message).
// Thread-safety: the calibrator is immutable; Fit() is const and keeps no state.
// Edges: samples are steady when the command has not changed for settle_s; fewer steady
// samples than needed on either side of centre, no forward motion, or a fit whose calibration
// the firmware would reject give an error status with the reason.

#include <vector>

#include "autopilot/calibration/calibration_file.hpp"
#include "autopilot/core/status.hpp"

namespace autopilot::calibration {

struct ManoeuvreSample {
  double time_s = 0.0;
  int servo_goal_ticks = 2048;  // commanded servo position
  double duty_permille = 0.0;   // commanded motor duty, signed
  double speed_mps = 0.0;       // measured (wheel odometry, GNSS or the simulator)
  double yaw_rate_radps = 0.0;  // measured (gyro z)
};

struct SteeringFit {
  SteeringCorrection correction;  // ready for the config block and the firmware
  double centre_ticks = 0.0;      // fitted, before rounding
  double ticks_per_rad_left = 0.0;
  double ticks_per_rad_right = 0.0;
  double steering_rms_rad = 0.0;  // residual of the servo map over the steady samples
  double speed_rms_mps = 0.0;     // residual of the drive map over the moving samples
  int steering_samples = 0;
  int drive_samples = 0;
};

class SteeringCalibrator {
 public:
  struct Options {
    double wheelbase_m = 0.26;       // (0.05, 2]
    double settle_s = 1.0;           // command unchanged this long before a sample counts, [0, 60]
    double min_speed_mps = 0.25;     // slower samples give no steering angle, (0, 10]
    double moving_speed_mps = 0.05;  // faster counts as moving for the drive fit, (0, 1]
    int min_samples_per_side = 10;   // steady samples each side of centre, [2, 1e6]
    int min_drive_samples = 10;      // moving steady samples for a direction's drive fit
    // The limits written: the fitted angle at the extreme position held on each side, or this
    // if smaller, rad, (0, 1.5].
    double max_steering_rad = 0.6;
    core::Status Validate() const;
  };

  static core::StatusOr<SteeringCalibrator> Create(const Options& options);
  core::StatusOr<SteeringFit> Fit(const std::vector<ManoeuvreSample>& samples) const;

 private:
  explicit SteeringCalibrator(const Options& options) : options_(options) {}
  Options options_;
};

}  // namespace autopilot::calibration
