// The absolute corrections besides GNSS: the magnetometer heading (with its field checks) and the
// map-matched pose (gated, with the jump rule), and the pose prior that replaces the position.

#include <cmath>

#include "robot_ekf_internal.hpp"

namespace autopilot::estimation {

using namespace ekf_internal;

Outcome RobotEkf::Impl::ApplyMag(FilterState& s, const ImuSample& m) {
  if (!options.use_magnetometer) return Outcome::kNone;
  if (!std::isfinite(m.mag_x_ut) || !std::isfinite(m.mag_y_ut) || !std::isfinite(m.mag_z_ut)) {
    return Outcome::kRejectedQuality;
  }
  const double horizontal = std::hypot(m.mag_x_ut, m.mag_y_ut);
  const double norm = std::hypot(horizontal, m.mag_z_ut);
  if (std::abs(norm - options.mag_expected_norm_ut) > options.mag_norm_tolerance_ut) {
    return Outcome::kRejectedQuality;
  }
  const double inclination = std::atan2(-m.mag_z_ut, horizontal);  // z up: field points down.
  if (std::abs(inclination - options.mag_expected_inclination_rad) >
      options.mag_inclination_tolerance_rad) {
    return Outcome::kRejectedQuality;
  }
  const double yaw =
      WrapAngleRad(kPi / 2 - options.mag_declination_rad - std::atan2(m.mag_y_ut, m.mag_x_ut));
  // Heading without a trusted magnetometer comes from GNSS; the magnetometer only refines it.
  // A calibrated one (mag_initialises_heading) sets it at rest from a reading that passed the
  // field norm and inclination checks; and sets it again where the filter has lost it (its yaw
  // standard deviation beyond the disagreement it would gate the magnetometer with: after seconds
  // without the gyro, say), which no gate against that yaw could otherwise let in.
  const bool lost = s.heading_initialised && options.mag_initialises_heading &&
                    !(std::sqrt(s.p(kYaw, kYaw)) <= options.mag_max_disagreement_rad);
  if (!s.heading_initialised || lost) {
    if (!options.mag_initialises_heading) return Outcome::kNone;
    s.x(kYaw) = yaw;
    s.p.row(kYaw).setZero();
    s.p.col(kYaw).setZero();
    s.p(kYaw, kYaw) = options.mag_heading_stddev_rad * options.mag_heading_stddev_rad;
    s.heading_initialised = true;
    return Outcome::kAccepted;
  }
  if (std::abs(WrapAngleRad(yaw - s.x(kYaw))) > options.mag_max_disagreement_rad) {
    return Outcome::kRejectedQuality;
  }
  Update u;
  u.model = Model::kHeading;
  u.dim = 1;
  u.z(0) = yaw;
  u.r.setIdentity();
  u.r(0, 0) = options.mag_heading_stddev_rad * options.mag_heading_stddev_rad;
  u.gate = gate[1];
  return Correct(s, u, EkfSource::kMagnetometer);
}

// A map-matched pose: gated against the filter; a persistent disagreement is taken with the
// covariance grown by it (the GNSS jump rule).
Outcome RobotEkf::Impl::ApplyMapPose(FilterState& s, const MapPoseSample& m) {
  if (!s.position_initialised || !s.heading_initialised) return Outcome::kNone;
  Update u;
  u.model = Model::kPose;
  u.dim = 3;
  u.z << m.x_m, m.y_m, m.yaw_rad;
  u.r = m.covariance;
  u.gate = gate[3];
  const FilterState before = s;
  Outcome o = Correct(s, u, EkfSource::kMapMatch);
  if (o == Outcome::kGated) {
    if (s.map_jump_count == 0) s.map_jump_first_t_us = m.t_us;
    ++s.map_jump_count;
    const bool persistent =
        s.map_jump_count >= options.map_jump_persist_matches &&
        ToSeconds(m.t_us - s.map_jump_first_t_us) >= options.map_jump_persist_s;
    if (persistent && GnssContradictsJump(before, u.innovation.head<2>(), m.t_us)) {
      ++s.map_jumps_refused;
      s.map_jump_count = 0;  // the next try needs as many matches again, and asks again
    } else if (persistent) {
      s = before;
      const Eigen::Vector3d nu = u.innovation;
      s.p.block<3, 3>(kX, kX) += nu * nu.transpose();
      Update u2 = u;
      u2.r *= options.map_jump_noise_factor;
      u2.gate = 0.0;
      Correct(s, u2, EkfSource::kMapMatch);
      // The window's fixes are offsets from the estimate: from the one it jumped to now.
      const Eigen::Vector2d moved = s.x.segment<2>(kX) - before.x.segment<2>(kX);
      for (IntegrityWindow::Fix& f : s.integrity.fixes) f.offset_m -= moved;
      EkfSourceHealth& h = health[static_cast<size_t>(Index(EkfSource::kMapMatch))];
      h.last_nis = u.nis;
      h.last_nis_ratio = u.nis / u.gate;
      s.map_jump_count = 0;
      s.map_accepted_t_us = m.t_us;
      o = Outcome::kJumpReaccepted;
    }
  } else {
    s.map_jump_count = 0;
    s.map_accepted_t_us = m.t_us;
  }
  return o;
}

// The GNSS as a second witness of a map jump: the integrity window's good fixes (offsets from
// the antenna at the estimate) against the jump. A jump the fixes can resolve (longer than
// kJumpWitnessSigmas of their mean's std, the bias included) that takes the car farther from
// their mean than the estimate is is contradicted: the matcher has taken a parallel road, a
// facade like another. A shorter jump, or no window of fixes (an outage), is the map's alone.
bool RobotEkf::Impl::GnssContradictsJump(const FilterState& s, const Eigen::Vector2d& jump_m,
                                         int64_t t_us) const {
  constexpr double kJumpWitnessSigmas = 2.0;
  if (!(options.integrity_window_s > 0.0)) return false;
  const std::optional<IntegrityMean> w = WindowMean(s.integrity, t_us, options.integrity_window_s);
  if (!w) return false;
  const double sd = std::sqrt(w->var_m2 / w->n +
                              options.gnss_bias_stddev_m * options.gnss_bias_stddev_m +
                              s.p(kX, kX) + s.p(kY, kY));
  if (jump_m.norm() <= kJumpWitnessSigmas * sd) return false;
  return (w->offset_m - jump_m).norm() > w->offset_m.norm();
}

// The told pose replaces the position (and heading): its rows and columns are cleared, so
// nothing the filter believed before stays correlated with it (the GNSS bias keeps its own
// estimate and variance). A jump in progress starts over.
Outcome RobotEkf::Impl::ApplyPosePrior(FilterState& s, const PosePriorSample& m) const {
  s.x(kX) = m.x_m;
  s.x(kY) = m.y_m;
  if (m.has_yaw) s.x(kYaw) = m.yaw_rad;
  for (int i : {kX, kY, kYaw}) {
    if (i == kYaw && !m.has_yaw) continue;
    s.p.row(i).setZero();
    s.p.col(i).setZero();
  }
  const double var = m.position_stddev_m * m.position_stddev_m;
  s.p(kX, kX) = var;
  s.p(kY, kY) = var;
  if (m.has_yaw) {
    s.p(kYaw, kYaw) = m.yaw_stddev_rad * m.yaw_stddev_rad;
    s.heading_initialised = true;
  }
  s.position_initialised = true;
  s.jump_count = 0;
  s.map_jump_count = 0;
  return Outcome::kAccepted;
}

}  // namespace autopilot::estimation
