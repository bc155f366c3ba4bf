#pragma once
// The car's speed from its motor's duty, for a robot without a wheel encoder: duty x the speed
// at full duty x a gain learned online (as ArduPilot Rover learns its cruise throttle) from the
// GNSS receiver's Doppler ground speed, or where there is none (an outage, beside buildings)
// from the lidar odometry's forward motion, handed to the EKF as a speed measurement with a
// wide standard deviation while the duty is steady (the motor lags a change of duty), or, with
// `time_constant_s` > 0, always: the motor modelled as a first-order lag with capped
// acceleration, its standard deviation widened by the model's gap to its target.
//
// Units: duty in [-1, 1] (negative reverses), speeds m/s, times microseconds, distances m.
// Thread-safety: not thread-safe; one owner (the EKF task).
// Edges: an invalid duty sample resets the steady state; below min_duty nothing is measured
// (the zero-velocity update covers a standing car); odometry over a change of duty, over a
// short interval, or too uncertain along x teaches nothing; the gain stays in [0.5, 1.5].

#include <cstdint>
#include <optional>

#include "autopilot/core/status.hpp"

namespace autopilot::estimation {

struct MotorSpeedSample {
  std::int64_t t_us = 0;
  double speed_mps = 0.0;
  double variance_m2ps2 = 0.0;
};

class MotorSpeed {
 public:
  struct Options {
    double full_duty_speed_mps = 1.5;   // the duty map's speed at full duty, (0, 10]
    double stddev_mps = 0.1;            // of a measurement, plus stddev_fraction x |speed|, (0, 2]
    double stddev_fraction = 0.15;      // [0, 1]
    double settle_s = 0.5;              // the duty held this long before it measures, [0, 5]
    double steady_band = 0.02;          // a duty within this of the steady one is steady, (0, 1]
    double min_duty = 0.005;            // |duty| below this: the motor is off, [0, 1)
    double rate_hz = 10.0;              // at most this many measurements a second, (0, 100]
    double learn_weight = 0.05;         // per odometry sample, (0, 1]
    double min_learn_interval_s = 0.1;  // odometry over less than this teaches nothing, [0, 10]
    double max_odometry_variance_m2 = 0.002;  // of dx; more uncertain teaches nothing, > 0
    double min_learn_speed_mps = 0.2;         // the nominal speed, > 0
    // The odometry teaches only when no ground speed came for this long, s, [0, 600].
    double ground_speed_hold_s = 2.0;
    // The motor's lag model: 0 = measure only a settled duty; else its time constant, s,
    // [0, 5], and its acceleration cap, m/s^2, (0, 20].
    double time_constant_s = 0.0;
    double max_accel_mps2 = 1.5;
    core::Status Validate() const;
  };

  explicit MotorSpeed(const Options& options) : options_(options) {}

  // A duty reading at t_us; a speed measurement when the duty has been steady long enough.
  std::optional<MotorSpeedSample> OnDuty(std::int64_t t_us, double duty, bool valid);
  // The GNSS receiver's ground speed (Doppler, >= 0: forward and reverse alike) at t_us.
  void OnGroundSpeed(std::int64_t t_us, double speed_mps);
  // The lidar odometry's forward motion dx_m (variance var_dx_m2) from t0_us to t1_us.
  void OnOdometry(std::int64_t t0_us, std::int64_t t1_us, double dx_m, double var_dx_m2);

  double gain() const { return gain_; }
  int learned() const { return learned_; }  // odometry samples that taught the gain

 private:
  Options options_;
  double steady_duty_ = 0.0;
  std::int64_t steady_since_us_ = -1;
  std::int64_t last_sample_us_ = -1;
  std::optional<MotorSpeedSample> Modelled(std::int64_t t_us, double duty);

  double gain_ = 1.0;
  int learned_ = 0;
  std::int64_t last_ground_speed_us_ = -1;
  bool has_model_ = false;
  double model_speed_ = 0.0;
  std::int64_t model_t_us_ = 0;
};

}  // namespace autopilot::estimation
