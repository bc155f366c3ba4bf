#include "autopilot/estimation/motor_speed.hpp"

#include <algorithm>
#include <cmath>

namespace autopilot::estimation {

namespace {
constexpr double kUsPerS = 1e6;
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
  return core::Status::Ok();
}

std::optional<MotorSpeedSample> MotorSpeed::OnDuty(std::int64_t t_us, double duty, bool valid) {
  if (!valid || !std::isfinite(duty)) {
    steady_since_us_ = -1;
    return std::nullopt;
  }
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

void MotorSpeed::OnOdometry(std::int64_t t0_us, std::int64_t t1_us, double dx_m, double var_dx_m2) {
  const double dt_s = static_cast<double>(t1_us - t0_us) / kUsPerS;
  const double nominal = steady_duty_ * options_.full_duty_speed_mps;
  if (steady_since_us_ < 0 || steady_since_us_ > t0_us || dt_s < options_.min_learn_interval_s ||
      !(dt_s > 0.0) || std::abs(nominal) < options_.min_learn_speed_mps || !std::isfinite(dx_m) ||
      !(var_dx_m2 < options_.max_odometry_variance_m2))
    return;
  const double ratio = std::clamp(dx_m / dt_s / nominal, 0.5, 1.5);
  gain_ += (ratio - gain_) * options_.learn_weight;
  ++learned_;
}

}  // namespace autopilot::estimation
