#include "autopilot/estimation/motor_speed.hpp"

#include <algorithm>
#include <cmath>

namespace autopilot::estimation {

namespace {
constexpr double kUsPerS = 1e6;
constexpr double kSettledMps = 0.02;  // the lag model this close to its target: settled
}  // namespace

core::Status MotorSpeed::Options::Validate() const {
  const auto bad = [](const char* what) {
    return core::InvalidArgumentError(std::string("motor speed: ") + what);
  };
  if (!(full_duty_speed_mps > 0.0 && full_duty_speed_mps <= 10.0))
    return bad("full_duty_speed_mps must be in (0, 10]");
  if (!(stddev_mps > 0.0 && stddev_mps <= 2.0)) return bad("stddev_mps must be in (0, 2]");
  if (!(stddev_fraction >= 0.0 && stddev_fraction <= 1.0))
    return bad("stddev_fraction must be in [0, 1]");
  if (!(settle_s >= 0.0 && settle_s <= 5.0)) return bad("settle_s must be in [0, 5]");
  if (!(steady_band > 0.0 && steady_band <= 1.0)) return bad("steady_band must be in (0, 1]");
  if (!(min_duty >= 0.0 && min_duty < 1.0)) return bad("min_duty must be in [0, 1)");
  if (!(rate_hz > 0.0 && rate_hz <= 100.0)) return bad("rate_hz must be in (0, 100]");
  if (!(learn_weight > 0.0 && learn_weight <= 1.0)) return bad("learn_weight must be in (0, 1]");
  if (!(min_learn_interval_s >= 0.0 && min_learn_interval_s <= 10.0))
    return bad("min_learn_interval_s must be in [0, 10]");
  if (!(max_odometry_variance_m2 > 0.0)) return bad("max_odometry_variance_m2 must be > 0");
  if (!(min_learn_speed_mps > 0.0)) return bad("min_learn_speed_mps must be > 0");
  if (!(ground_speed_hold_s >= 0.0 && ground_speed_hold_s <= 600.0))
    return bad("ground_speed_hold_s must be in [0, 600]");
  if (!(time_constant_s >= 0.0 && time_constant_s <= 5.0))
    return bad("time_constant_s must be in [0, 5]");
  if (!(max_accel_mps2 > 0.0 && max_accel_mps2 <= 20.0))
    return bad("max_accel_mps2 must be in (0, 20]");
  return core::Status::Ok();
}

std::optional<MotorSpeedSample> MotorSpeed::OnDuty(std::int64_t t_us, double duty, bool valid) {
  if (!valid || !std::isfinite(duty)) {
    steady_since_us_ = -1;
    has_model_ = false;
    return std::nullopt;
  }
  if (options_.time_constant_s > 0.0) return Modelled(t_us, duty);
  if (steady_since_us_ < 0 || std::abs(duty - steady_duty_) > options_.steady_band) {
    steady_duty_ = duty;
    steady_since_us_ = t_us;
    return std::nullopt;
  }
  if (std::abs(duty) < options_.min_duty ||
      static_cast<double>(t_us - steady_since_us_) < options_.settle_s * kUsPerS ||
      (last_sample_us_ >= 0 &&
       static_cast<double>(t_us - last_sample_us_) < kUsPerS / options_.rate_hz - 1.0))
    return std::nullopt;
  last_sample_us_ = t_us;
  const double v = duty * options_.full_duty_speed_mps * gain_;
  const double sd = options_.stddev_mps + options_.stddev_fraction * std::abs(v);
  return MotorSpeedSample{t_us, v, sd * sd};
}

// The motor as a first-order lag towards duty x full-duty speed x gain, its acceleration
// capped: a speed through changes of duty too, its standard deviation widened by the gap between
// the model and its target (how wrong the lag model can be there).
std::optional<MotorSpeedSample> MotorSpeed::Modelled(std::int64_t t_us, double duty) {
  if (steady_since_us_ < 0 || std::abs(duty - steady_duty_) > options_.steady_band) {
    steady_duty_ = duty;
    steady_since_us_ = t_us;
  }
  const double target =
      std::abs(duty) < options_.min_duty ? 0.0 : duty * options_.full_duty_speed_mps * gain_;
  if (!has_model_ || t_us < model_t_us_ || static_cast<double>(t_us - model_t_us_) > kUsPerS) {
    // No history (a start, a lost link): the model starts at its target, measuring nothing yet.
    has_model_ = true;
    model_speed_ = target;
    model_t_us_ = t_us;
    return std::nullopt;
  }
  const double dt_s = static_cast<double>(t_us - model_t_us_) / kUsPerS;
  model_t_us_ = t_us;
  const double wanted =
      (target - model_speed_) * (1.0 - std::exp(-dt_s / options_.time_constant_s));
  const double cap = options_.max_accel_mps2 * dt_s;
  model_speed_ += std::clamp(wanted, -cap, cap);
  if (std::abs(target) < 1e-9 && std::abs(model_speed_) < options_.min_learn_speed_mps * 0.25)
    return std::nullopt;  // standing: the zero-velocity update's business
  if (last_sample_us_ >= 0 &&
      static_cast<double>(t_us - last_sample_us_) < kUsPerS / options_.rate_hz - 1.0)
    return std::nullopt;
  last_sample_us_ = t_us;
  const double sd = options_.stddev_mps + options_.stddev_fraction * std::abs(model_speed_) +
                    std::abs(target - model_speed_);
  return MotorSpeedSample{t_us, model_speed_, sd * sd};
}

void MotorSpeed::OnGroundSpeed(std::int64_t t_us, double speed_mps) {
  if (!std::isfinite(speed_mps) || speed_mps < 0.0) return;
  last_ground_speed_us_ = t_us;  // a teacher is there, whether or not it teaches now
  const double nominal = std::abs(steady_duty_) * options_.full_duty_speed_mps;
  // The motor settled: the duty held for settle_s and, with the lag model, the model at its
  // target (a step up takes the capped acceleration's time, not only the time constant's).
  const bool settled =
      steady_since_us_ >= 0 &&
      static_cast<double>(t_us - steady_since_us_) >= options_.settle_s * kUsPerS &&
      (options_.time_constant_s <= 0.0 ||
       std::abs(std::abs(model_speed_) - nominal * gain_) < kSettledMps);
  if (!settled || nominal < options_.min_learn_speed_mps) return;
  const double ratio = std::clamp(speed_mps / nominal, 0.5, 1.5);
  gain_ += (ratio - gain_) * options_.learn_weight;
  ++learned_;
}

void MotorSpeed::OnOdometry(std::int64_t t0_us, std::int64_t t1_us, double dx_m, double var_dx_m2) {
  // The receiver's Doppler speed is the better teacher: the lidar's odometry along a featureless
  // way can read little motion with a small variance (a degenerate match it cannot tell).
  if (last_ground_speed_us_ >= 0 &&
      static_cast<double>(t1_us - last_ground_speed_us_) < options_.ground_speed_hold_s * kUsPerS)
    return;
  const double dt_s = static_cast<double>(t1_us - t0_us) / kUsPerS;
  const double nominal = steady_duty_ * options_.full_duty_speed_mps;
  if (steady_since_us_ < 0 ||
      static_cast<double>(t0_us - steady_since_us_) < options_.settle_s * kUsPerS ||
      (options_.time_constant_s > 0.0 &&
       std::abs(std::abs(model_speed_) - std::abs(nominal) * gain_) >= kSettledMps) ||
      dt_s < options_.min_learn_interval_s || !(dt_s > 0.0) ||
      std::abs(nominal) < options_.min_learn_speed_mps || !std::isfinite(dx_m) ||
      !(var_dx_m2 < options_.max_odometry_variance_m2))
    return;
  const double ratio = std::clamp(dx_m / dt_s / nominal, 0.5, 1.5);
  gain_ += (ratio - gain_) * options_.learn_weight;
  ++learned_;
}

}  // namespace autopilot::estimation
