// GNSS fusion: the fix quality gate, the position update against antenna + bias (with the jump
// rule), the velocity update, the GNSS bias's Gauss-Markov decay, and the heading from GNSS.

#include <algorithm>
#include <cmath>

#include "robot_ekf_internal.hpp"

namespace autopilot::estimation {

using namespace ekf_internal;

// The GNSS bias over dt: first-order Gauss-Markov, b' = phi b with noise keeping it stationary
// at gnss_bias_stddev_m (state transition diag(I6, phi I2) applied to the covariance too).
void RobotEkf::Impl::DecayBias(FilterState& s, double dt_s) const {
  const double phi = std::exp(-dt_s / options.gnss_bias_time_constant_s);
  s.x.segment<2>(kGe) *= phi;
  s.p.block<6, 2>(0, kGe) *= phi;
  s.p.block<2, 6>(kGe, 0) *= phi;
  s.p.block<2, 2>(kGe, kGe) *= phi * phi;
  const double q = options.gnss_bias_stddev_m * options.gnss_bias_stddev_m * (1.0 - phi * phi);
  s.p(kGe, kGe) += q;
  s.p(kGn, kGn) += q;
}

bool RobotEkf::Impl::GnssQualityOk(const GnssSample& g) const {
  if (!std::isfinite(g.lat_deg) || !std::isfinite(g.lon_deg) || std::abs(g.lat_deg) > 90.0 ||
      std::abs(g.lon_deg) > 180.0 || !std::isfinite(g.alt_m)) {
    return false;
  }
  if (g.fix_quality < options.gnss_min_fix_quality || g.fix_quality == 0 || g.fix_quality == 6) {
    return false;
  }
  if (g.satellites < options.gnss_min_satellites) return false;
  if (!(g.hdop <= options.gnss_max_hdop) || !(g.hdop > 0.0)) return false;
  if (g.has_rmc && options.gnss_reject_estimated_mode &&
      (!g.rmc_valid || g.rmc_mode == 'E' || g.rmc_mode == 'N')) {
    return false;
  }
  return true;
}

// The GNSS antenna's offset from base_link in the map frame, at the state's heading.
Eigen::Vector2d RobotEkf::Impl::AntennaOffset(const FilterState& s) const {
  const double c = std::cos(s.x(kYaw)), sn = std::sin(s.x(kYaw));
  return {c * options.gnss_antenna_x_m - sn * options.gnss_antenna_y_m,
          sn * options.gnss_antenna_x_m + c * options.gnss_antenna_y_m};
}

std::optional<IntegrityMean> ekf_internal::WindowMean(const IntegrityWindow& w, int64_t now_us,
                                                      double window_s) {
  const int64_t from_us = now_us - static_cast<int64_t>(std::llround(window_s * 1e6));
  IntegrityMean m;
  m.first_us = now_us;
  for (int i = 0; i < w.count; ++i) {
    const IntegrityWindow::Fix& f = w.At(i);
    if (f.t_us < from_us || f.t_us > now_us) continue;
    m.offset_m += f.offset_m;
    m.var_m2 += f.var_m2;
    m.first_us = std::min(m.first_us, f.t_us);
    ++m.n;
  }
  if (m.n < kIntegrityMinFixes ||
      static_cast<double>(now_us - m.first_us) * 1e-6 < kIntegrityMinSpan * window_s) {
    return std::nullopt;
  }
  m.offset_m /= m.n;
  m.var_m2 /= m.n;
  return m;
}

// The integrity check (Options::integrity_window_s): each good fix's disagreement with the
// estimate (the fix against the antenna at the estimated pose, the bias estimate not taken off:
// a wrong lock hides in it) joins a window; while the map is in use, a window whose mean is off
// by more than the alert limit and by more than 3 sigma of what the fixes, the bias and the
// estimate allow, on a lock the GNSS never confirmed, is an alarm. Then the estimate moves onto
// the fixes' mean, its position covariance covers the disagreement (the map matcher's window
// then holds both places) and the bias starts over at its prior. True on an alarm, the fix then
// used.
bool RobotEkf::Impl::IntegrityAlarm(FilterState& s, const GnssSample& g, const Eigen::Vector2d& z,
                                    double fix_var, bool map_in_use) const {
  if (!(options.integrity_window_s > 0.0)) return false;
  const Eigen::Vector2d antenna = s.x.segment<2>(kX) + AntennaOffset(s);
  IntegrityWindow& w = s.integrity;
  w.Push({g.t_us, z - antenna, fix_var});
  if (!map_in_use) {
    s.lock_confirmed = false;  // the next lock is a new one
    return false;
  }
  const std::optional<IntegrityMean> window = WindowMean(w, g.t_us, options.integrity_window_s);
  if (!window) return false;
  const Eigen::Vector2d mean = window->offset_m;
  const double var = window->var_m2;
  const int n = window->n;
  const int64_t first_us = window->first_us;
  const double position_sd = LargerAxisStddevM(s.p.block<2, 2>(kX, kX));
  const double allowed_m = std::max(
      options.integrity_alert_m,
      3.0 * std::sqrt(var + options.gnss_bias_stddev_m * options.gnss_bias_stddev_m +
                      position_sd * position_sd));
  // A lock the GNSS has agreed with (half the alert limit over a whole window) is confirmed:
  // a later disagreement is the GNSS's (a jump, a datum shift), and the map keeps the estimate.
  if (mean.norm() <= 0.5 * options.integrity_alert_m) s.lock_confirmed = true;
  if (mean.norm() <= allowed_m) return false;
  if (s.lock_confirmed) {
    ++s.integrity_gnss_distrusted;
    w.count = 0;  // one count per window
    return false;
  }
  // Re-localise on the GNSS: the position at the fixes' mean, the bias at its prior.
  s.x(kX) += mean.x();
  s.x(kY) += mean.y();
  s.x.segment<2>(kGe).setZero();
  for (int i : {kX, kY, kGe, kGn}) {
    s.p.row(i).setZero();
    s.p.col(i).setZero();
  }
  s.p.block<2, 2>(kX, kX) = mean * mean.transpose() + var * Eigen::Matrix2d::Identity();
  s.p.block<2, 2>(kGe, kGe) =
      options.gnss_bias_stddev_m * options.gnss_bias_stddev_m * Eigen::Matrix2d::Identity();
  s.integrity_alarm_t_us = g.t_us;
  s.integrity_offset_m = mean.norm();
  s.integrity_window_s = ToSeconds(g.t_us - first_us);
  s.integrity_fixes = n;
  ++s.integrity_alarms;
  s.lock_confirmed = false;
  s.map_accepted_t_us = -1;
  s.jump_count = 0;
  w.count = 0;
  return true;
}

void RobotEkf::Impl::ApplyGnss(FilterState& s, const GnssSample& g,
                               std::array<Result, 2>& results) {
  results[0].source = EkfSource::kGnssPosition;
  results[1].source = EkfSource::kGnssVelocity;
  if (!GnssQualityOk(g)) {
    results[0].outcome = Outcome::kRejectedQuality;
    if (g.has_velocity) results[1].outcome = Outcome::kRejectedQuality;
    s.jump_count = 0;
    return;
  }
  double e = 0.0, n = 0.0, up = 0.0;
  enu.Forward(g.lat_deg, g.lon_deg, g.alt_m, e, n, up);
  const Eigen::Vector2d z(e, n);
  const double sd = std::max(options.gnss_min_position_stddev_m,
                             g.position_stddev_m > 0.0 && std::isfinite(g.position_stddev_m)
                                 ? g.position_stddev_m
                                 : options.gnss_uere_m * g.hdop);
  const bool map_in_use =
      s.map_accepted_t_us >= 0 && ToSeconds(g.t_us - s.map_accepted_t_us) <= options.map_in_use_s;
  // The fix's error is the bias (a state, see the header) plus what is left: the white part.
  const double bias_var = options.gnss_bias_stddev_m * options.gnss_bias_stddev_m;
  const double floor_var = options.gnss_min_position_stddev_m * options.gnss_min_position_stddev_m;
  // One fix's own error over the bias; fused one after another, at least the residual floor
  // (its time-correlated part, see the header).
  const double fix_var = std::max(floor_var, sd * sd - bias_var);
  const double var =
      std::max(fix_var, options.gnss_residual_stddev_m * options.gnss_residual_stddev_m);
  const Eigen::Matrix2d r_pos = var * Eigen::Matrix2d::Identity();

  if (!s.position_initialised) {
    // Position = fix - bias, the bias at its prior (zero, gnss_bias_stddev_m): the two are
    // correlated from the start, so a later map match corrects the bias as well.
    const Eigen::Vector2d antenna = AntennaOffset(s);
    s.x(kX) = e - antenna.x() - s.x(kGe);
    s.x(kY) = n - antenna.y() - s.x(kGn);
    for (int i : {kX, kY}) {
      s.p.row(i).setZero();
      s.p.col(i).setZero();
    }
    const Eigen::Matrix2d p_bb = s.p.block<2, 2>(kGe, kGe);
    s.p.block<2, 2>(kX, kX) = fix_var * Eigen::Matrix2d::Identity() + p_bb;
    s.p.block<2, 2>(kX, kGe) = -p_bb;
    s.p.block<2, 2>(kGe, kX) = -p_bb;
    s.position_initialised = true;
    results[0].outcome = Outcome::kAccepted;
  } else if (IntegrityAlarm(s, g, z, sd * sd, map_in_use)) {
    results[0].outcome = Outcome::kJumpReaccepted;
  } else {
    Update u;
    u.model = Model::kGnssPosition;
    u.dim = 2;
    u.z.head<2>() = z;
    u.r.setZero();
    u.r.topLeftCorner<2, 2>() = r_pos;
    u.r(2, 2) = 1.0;
    u.antenna_x_m = options.gnss_antenna_x_m;
    u.antenna_y_m = options.gnss_antenna_y_m;
    u.gate = gate[2];
    FilterState before = s;
    Outcome o = Correct(s, u, EkfSource::kGnssPosition);
    if (o == Outcome::kGated) {
      if (s.jump_count == 0) s.jump_first_t_us = g.t_us;
      ++s.jump_count;
      const bool persists = s.jump_count >= options.gnss_jump_persist_fixes &&
                            ToSeconds(g.t_us - s.jump_first_t_us) >= options.gnss_jump_persist_s;
      if (persists && !map_in_use) {
        // The jump is real (multipath ended, the filter drifted): take it, with the position
        // covariance grown by the innovation and the fix's noise inflated (the bias keeps its
        // estimate: without a map in use nothing tells a drift from a new bias).
        s = before;
        const Eigen::Vector2d nu = u.innovation.head<2>();
        s.p.block<2, 2>(kX, kX) += nu * nu.transpose();
        Update u2 = u;
        u2.r.topLeftCorner<2, 2>() *= options.gnss_jump_noise_factor;
        u2.gate = 0.0;
        Correct(s, u2, EkfSource::kGnssPosition);
        EkfSourceHealth& h = health[static_cast<size_t>(Index(EkfSource::kGnssPosition))];
        h.last_nis = u.nis;
        h.last_nis_ratio = u.nis / u.gate;
        s.jump_count = 0;
        o = Outcome::kJumpReaccepted;
      }
    } else {
      s.jump_count = 0;
    }
    results[0].outcome = o;
  }

  if (!s.heading_initialised) {
    TryInitHeading(s, g, z, sd);
    // The velocity waits for the heading: with the yaw unknown its linearisation is meaningless.
    return;
  }
  if (g.has_velocity) {
    if (!std::isfinite(g.speed_mps) || !std::isfinite(g.course_rad) || g.speed_mps < 0.0) {
      results[1].outcome = Outcome::kRejectedQuality;
      return;
    }
    Update u;
    u.model = Model::kGnssVelocity;
    u.dim = 2;
    u.z(0) = g.speed_mps * std::sin(g.course_rad);  // East.
    u.z(1) = g.speed_mps * std::cos(g.course_rad);  // North.
    u.r.setIdentity();
    u.r(0, 0) = u.r(1, 1) = options.gnss_velocity_stddev_mps * options.gnss_velocity_stddev_mps;
    u.gate = gate[2];
    results[1].outcome = Correct(s, u, EkfSource::kGnssVelocity);
  }
}

void RobotEkf::Impl::TryInitHeading(FilterState& s, const GnssSample& g, const Eigen::Vector2d& z,
                                    double sd) {
  if (g.has_velocity && !(g.speed_mps >= options.heading_init_min_speed_mps)) {
    s.baseline_started = false;
    return;
  }
  if (!s.baseline_started) {
    s.baseline_started = true;
    s.baseline_start_m = z;
    s.baseline_start_t_us = g.t_us;
    return;
  }
  const Eigen::Vector2d d = z - s.baseline_start_m;
  const double dist = d.norm();
  if (dist < options.heading_init_baseline_m) return;
  const double dt = ToSeconds(g.t_us - s.baseline_start_t_us);
  if (!(dt > 0.0) || dist / dt < options.heading_init_min_speed_mps) {
    s.baseline_started = false;
    return;
  }
  const double bearing = std::atan2(d.y(), d.x());
  const double speed_before = s.x(kV);
  double yaw = bearing;
  double var = std::pow(2.0 * sd / dist, 2);
  if (g.has_velocity) {
    const double course_yaw = WrapAngleRad(kPi / 2 - g.course_rad);
    // A turn during the baseline makes bearing and course disagree: start again.
    if (std::abs(WrapAngleRad(course_yaw - bearing)) > 0.5) {
      s.baseline_started = true;
      s.baseline_start_m = z;
      s.baseline_start_t_us = g.t_us;
      return;
    }
    yaw = course_yaw;
    var = std::pow(options.gnss_velocity_stddev_mps / g.speed_mps, 2);
    s.x(kV) = g.speed_mps;
  } else {
    s.x(kV) = dist / dt;
  }
  // The course is the direction of travel: when the wheel speed says the robot reverses
  // (speed estimate confidently negative), the robot faces the other way.
  const double v_sd = std::sqrt(std::max(0.0, s.p(kV, kV)));
  if (speed_before < 0.0 && -speed_before > 2.0 * v_sd) {
    yaw += kPi;
    s.x(kV) = -s.x(kV);
  }
  s.x(kYaw) = WrapAngleRad(yaw);
  for (int i : {kYaw, kV}) {
    s.p.row(i).setZero();
    s.p.col(i).setZero();
  }
  s.p(kYaw, kYaw) = var;
  s.p(kV, kV) = g.has_velocity
                    ? options.gnss_velocity_stddev_mps * options.gnss_velocity_stddev_mps
                    : options.initial_speed_stddev_mps * options.initial_speed_stddev_mps;
  s.heading_initialised = true;
}

Eigen::Vector2d RobotEkf::ToEnu(double lat_deg, double lon_deg, double alt_m) const {
  double e = 0.0, n = 0.0, u = 0.0;
  impl_->enu.Forward(lat_deg, lon_deg, alt_m, e, n, u);
  return {e, n};
}

}  // namespace autopilot::estimation
