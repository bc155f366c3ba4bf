#include "autopilot/calibration/steering_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "checks.hpp"

namespace autopilot::calibration {
namespace {

using internal::InRange;

std::string Fmt(double v, int decimals = 3) { return internal::FormatFixed(v, decimals); }

struct AnglePoint {
  double ticks;
  double angle_rad;
};

// Least-squares gains of angle = gain (ticks - centre) above and below `centre`; returns the
// summed squared residual.
double SideFit(const std::vector<AnglePoint>& pts, double centre, double* gain_upper,
               double* gain_lower) {
  double su = 0.0, suu = 0.0, sl = 0.0, sll = 0.0;
  for (const auto& p : pts) {
    const double d = p.ticks - centre;
    if (d > 0.0) {
      su += d * p.angle_rad;
      suu += d * d;
    } else {
      sl += d * p.angle_rad;
      sll += d * d;
    }
  }
  *gain_upper = suu > 0.0 ? su / suu : 0.0;
  *gain_lower = sll > 0.0 ? sl / sll : 0.0;
  double cost = 0.0;
  for (const auto& p : pts) {
    const double d = p.ticks - centre;
    const double e = p.angle_rad - (d > 0.0 ? *gain_upper : *gain_lower) * d;
    cost += e * e;
  }
  return cost;
}

// A line speed = a duty + b through (duty, speed); false if the duties do not vary.
bool LineFit(const std::vector<std::pair<double, double>>& pts, double* a, double* b, double* rms) {
  const double n = static_cast<double>(pts.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& [x, y] : pts) {
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  const double den = n * sxx - sx * sx;
  if (!(std::abs(den) > 1e-9 * n * n)) return false;
  *a = (n * sxy - sx * sy) / den;
  *b = (sy - *a * sx) / n;
  double ss = 0.0;
  for (const auto& [x, y] : pts) ss += (y - (*a * x + *b)) * (y - (*a * x + *b));
  *rms = std::sqrt(ss / n);
  return true;
}

}  // namespace

core::Status SteeringCalibrator::Options::Validate() const {
  if (!(InRange(wheelbase_m, 0.0, 2.0) && wheelbase_m > 0.05)) {
    return core::InvalidArgumentError("wheelbase_m must be in (0.05, 2], got " + Fmt(wheelbase_m));
  }
  if (!InRange(settle_s, 0.0, 60.0)) {
    return core::InvalidArgumentError("settle_s must be in [0, 60], got " + Fmt(settle_s));
  }
  if (!InRange(min_speed_mps, 1e-6, 10.0)) {
    return core::InvalidArgumentError("min_speed_mps must be in (0, 10], got " +
                                      Fmt(min_speed_mps));
  }
  if (!InRange(moving_speed_mps, 1e-6, 1.0)) {
    return core::InvalidArgumentError("moving_speed_mps must be in (0, 1], got " +
                                      Fmt(moving_speed_mps));
  }
  if (min_samples_per_side < 2 || min_samples_per_side > 1000000 || min_drive_samples < 2 ||
      min_drive_samples > 1000000) {
    return core::InvalidArgumentError(
        "min_samples_per_side and min_drive_samples must be in [2, 1e6]");
  }
  if (!InRange(max_steering_rad, 1e-6, 1.5)) {
    return core::InvalidArgumentError("max_steering_rad must be in (0, 1.5], got " +
                                      Fmt(max_steering_rad));
  }
  return core::Status::Ok();
}

core::StatusOr<SteeringCalibrator> SteeringCalibrator::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return SteeringCalibrator(options);
}

core::StatusOr<SteeringFit> SteeringCalibrator::Fit(
    const std::vector<ManoeuvreSample>& samples) const {
  // Steady samples: the command unchanged for settle_s.
  std::vector<AnglePoint> angles;
  std::vector<std::pair<double, double>> forward;
  std::vector<std::pair<double, double>> reverse;
  double changed_s = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < samples.size(); ++i) {
    const ManoeuvreSample& s = samples[i];
    if (!std::isfinite(s.time_s) || !std::isfinite(s.duty_permille) ||
        !std::isfinite(s.speed_mps) || !std::isfinite(s.yaw_rate_radps)) {
      continue;
    }
    if (i == 0 || s.servo_goal_ticks != samples[i - 1].servo_goal_ticks ||
        s.duty_permille != samples[i - 1].duty_permille) {
      changed_s = s.time_s;
    }
    if (s.time_s - changed_s < options_.settle_s) continue;
    if (std::abs(s.speed_mps) >= options_.min_speed_mps) {
      // Kinematic bicycle at steady state: tan(delta) = wheelbase * yaw_rate / speed.
      angles.push_back({static_cast<double>(s.servo_goal_ticks),
                        std::atan(options_.wheelbase_m * s.yaw_rate_radps / s.speed_mps)});
    }
    if (s.duty_permille > 0.0 && s.speed_mps > options_.moving_speed_mps) {
      forward.emplace_back(s.duty_permille, s.speed_mps);
    } else if (s.duty_permille < 0.0 && s.speed_mps < -options_.moving_speed_mps) {
      reverse.emplace_back(s.duty_permille, s.speed_mps);
    }
  }
  if (angles.size() < 2u * static_cast<size_t>(options_.min_samples_per_side)) {
    return core::FailedPreconditionError(
        "too few steady samples with the robot moving: " + std::to_string(angles.size()) +
        " (hold each steering command for more than " + Fmt(options_.settle_s, 1) +
        " s while driving faster than " + Fmt(options_.min_speed_mps, 2) + " m/s)");
  }

  // Centre: the best of a one-tick grid over the commanded range, then golden-section.
  double lo_ticks = angles.front().ticks;
  double hi_ticks = angles.front().ticks;
  for (const auto& p : angles) {
    lo_ticks = std::min(lo_ticks, p.ticks);
    hi_ticks = std::max(hi_ticks, p.ticks);
  }
  double gu = 0.0;
  double gl = 0.0;
  double best_c = lo_ticks;
  double best_cost = std::numeric_limits<double>::infinity();
  for (double c = lo_ticks; c <= hi_ticks; c += 1.0) {
    const double cost = SideFit(angles, c, &gu, &gl);
    if (cost < best_cost) {
      best_cost = cost;
      best_c = c;
    }
  }
  double a = best_c - 1.0;
  double b = best_c + 1.0;
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  for (int i = 0; i < 40; ++i) {
    const double x1 = b - phi * (b - a);
    const double x2 = a + phi * (b - a);
    if (SideFit(angles, x1, &gu, &gl) < SideFit(angles, x2, &gu, &gl)) {
      b = x2;
    } else {
      a = x1;
    }
  }
  const double centre = 0.5 * (a + b);
  const double cost = SideFit(angles, centre, &gu, &gl);
  int n_upper = 0;
  int n_lower = 0;
  for (const auto& p : angles) {
    if (p.ticks - centre > 0.5) ++n_upper;
    if (p.ticks - centre < -0.5) ++n_lower;
  }
  // The limits: the fitted map at the extreme positions the manoeuvre held (noise-free, unlike
  // the largest single angle measured).
  const double upper_max = std::abs(gu * (hi_ticks - centre));
  const double lower_max = std::abs(gl * (lo_ticks - centre));
  if (n_upper < options_.min_samples_per_side || n_lower < options_.min_samples_per_side) {
    return core::FailedPreconditionError(
        "too few steady samples on one side of centre (" + std::to_string(n_lower) + " below, " +
        std::to_string(n_upper) + " above " + Fmt(centre, 1) + " ticks): steer both ways");
  }
  if (!(gu * gl > 0.0)) {
    return core::FailedPreconditionError(
        "servo map is not monotonic: the angle does not turn the same way on both sides of "
        "centre (gains " +
        Fmt(gu, 6) + " and " + Fmt(gl, 6) + " rad/tick)");
  }
  SteeringFit fit;
  fit.centre_ticks = centre;
  fit.steering_samples = static_cast<int>(angles.size());
  fit.steering_rms_rad = std::sqrt(cost / static_cast<double>(angles.size()));
  // gain > 0: the upper side turns left.
  const bool upper_is_left = gu > 0.0;
  const double left_gain = upper_is_left ? gu : gl;  // rad per tick, signed
  const double right_gain = upper_is_left ? gl : gu;
  const double left_max =
      std::min(upper_is_left ? upper_max : lower_max, options_.max_steering_rad);
  const double right_max =
      std::min(upper_is_left ? lower_max : upper_max, options_.max_steering_rad);
  fit.ticks_per_rad_left = std::abs(1.0 / left_gain);
  fit.ticks_per_rad_right = std::abs(1.0 / right_gain);
  SteeringCorrection& c = fit.correction;
  c.servo_centre_ticks = static_cast<int>(std::lround(centre));
  c.steering_left_mrad = static_cast<int>(std::lround(1000.0 * left_max));
  c.steering_right_mrad = -static_cast<int>(std::lround(1000.0 * right_max));
  c.servo_left_ticks = static_cast<int>(std::lround(centre + left_max / left_gain));
  c.servo_right_ticks = static_cast<int>(std::lround(centre - right_max / right_gain));
  // The firmware's own checks (firmware/core/steering.cpp Calibration::Validate).
  const auto in_ticks = [](int t) { return t >= 0 && t <= 4095; };
  if (!in_ticks(c.servo_centre_ticks) || !in_ticks(c.servo_left_ticks) ||
      !in_ticks(c.servo_right_ticks) || c.steering_left_mrad <= 0 || c.steering_right_mrad >= 0 ||
      !((c.servo_left_ticks - c.servo_centre_ticks) * (c.servo_right_ticks - c.servo_centre_ticks) <
        0)) {
    return core::FailedPreconditionError(
        "fitted calibration would be rejected by the firmware: centre " +
        std::to_string(c.servo_centre_ticks) + ", left " + std::to_string(c.servo_left_ticks) +
        " at " + std::to_string(c.steering_left_mrad) + " mrad, right " +
        std::to_string(c.servo_right_ticks) + " at " + std::to_string(c.steering_right_mrad) +
        " mrad");
  }

  if (forward.size() < static_cast<size_t>(options_.min_drive_samples)) {
    return core::FailedPreconditionError("too few steady forward samples for the drive fit: " +
                                         std::to_string(forward.size()));
  }
  double fa = 0.0, fb = 0.0, frms = 0.0;
  if (!LineFit(forward, &fa, &fb, &frms) || !(fa > 0.0)) {
    return core::FailedPreconditionError(
        "drive fit: speed does not grow with duty (hold at least two different forward duties)");
  }
  c.forward_mps_per_permille = fa;
  c.forward_deadband_permille = std::max(0.0, -fb / fa);
  double ss = frms * frms * static_cast<double>(forward.size());
  size_t n_drive = forward.size();
  if (reverse.size() >= static_cast<size_t>(options_.min_drive_samples)) {
    double ra = 0.0, rb = 0.0, rrms = 0.0;
    if (LineFit(reverse, &ra, &rb, &rrms) && ra > 0.0) {
      c.reverse_mps_per_permille = ra;
      c.reverse_deadband_permille = std::min(0.0, -rb / ra);
      ss += rrms * rrms * static_cast<double>(reverse.size());
      n_drive += reverse.size();
    }
  } else {
    // No reverse data: mirror the forward fit.
    c.reverse_mps_per_permille = fa;
    c.reverse_deadband_permille = -c.forward_deadband_permille;
  }
  fit.drive_samples = static_cast<int>(n_drive);
  fit.speed_rms_mps = std::sqrt(ss / static_cast<double>(n_drive));
  return fit;
}

}  // namespace autopilot::calibration
