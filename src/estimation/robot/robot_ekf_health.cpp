// Health reporting: the source names, the per-source counters kept through replays (Count,
// Tally), and EkfHealth with its convergence reason.

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "robot_ekf_internal.hpp"

namespace autopilot::estimation {

using namespace ekf_internal;

const char* EkfSourceName(EkfSource source) {
  switch (source) {
    case EkfSource::kImu:
      return "imu";
    case EkfSource::kGnssPosition:
      return "gnss_position";
    case EkfSource::kGnssVelocity:
      return "gnss_velocity";
    case EkfSource::kRelativePose:
      return "relative_pose";
    case EkfSource::kVisualOdometry:
      return "visual_odometry";
    case EkfSource::kSpeed:
      return "speed";
    case EkfSource::kMapMatch:
      return "map_match";
    case EkfSource::kMagnetometer:
      return "magnetometer";
    case EkfSource::kPosePrior:
      return "pose_prior";
  }
  return "unknown";
}

void RobotEkf::Impl::Count(EkfSourceCounters& c, Outcome o, int sign) {
  switch (o) {
    case Outcome::kAccepted:
      c.accepted += sign;
      break;
    case Outcome::kGated:
      c.gated += sign;
      break;
    case Outcome::kRejectedQuality:
      c.rejected_quality += sign;
      break;
    case Outcome::kJumpReaccepted:
      c.jump_reaccepted += sign;
      c.accepted += sign;
      break;
    case Outcome::kNone:
      break;
  }
}

void RobotEkf::Impl::Tally(const Event& ev, int sign) {
  for (const Result& r : ev.results) {
    if (r.outcome == Outcome::kNone) continue;
    EkfSourceHealth& h = health[static_cast<size_t>(Index(r.source))];
    Count(h.counters, r.outcome, sign);
    if (sign > 0 && (r.outcome == Outcome::kAccepted || r.outcome == Outcome::kJumpReaccepted)) {
      h.last_accepted_t_us = std::max(h.last_accepted_t_us, ev.t_us);
    }
  }
}

double LargerAxisStddevM(const Eigen::Matrix2d& position_covariance) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(position_covariance);
  return std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff()));
}

EkfHealth RobotEkf::Health() const {
  const Impl& m = *impl_;
  const Options& o = m.options;
  EkfHealth h;
  h.now_us = m.now_us;
  h.repropagations = m.repropagations;
  h.internal_errors = m.internal_errors;
  h.sources = m.health;
  const FilterState& s = m.Newest();
  h.position_initialised = m.started && s.position_initialised;
  h.heading_initialised = m.started && s.heading_initialised;
  h.integrity_alarms = s.integrity_alarms;
  h.integrity_gnss_distrusted = s.integrity_gnss_distrusted;
  h.map_jumps_refused = s.map_jumps_refused;
  h.position_stddev_m = LargerAxisStddevM(s.p.block<2, 2>(kX, kX));
  h.heading_stddev_rad = std::sqrt(std::max(0.0, s.p(kYaw, kYaw)));
  const int64_t timeout_us = static_cast<int64_t>(std::llround(o.source_timeout_s * 1e6));
  for (EkfSourceHealth& sh : h.sources) {
    // A source fused late (lagging but inside the horizon) is in use: its own mean lag is allowed.
    const int64_t lag_us = static_cast<int64_t>(std::llround(std::max(0.0, sh.lag_mean_s) * 1e6));
    sh.in_use =
        sh.last_accepted_t_us > 0 && m.now_us - sh.last_accepted_t_us <= timeout_us + lag_us;
    if (sh.lagging) {
      char buf[96];
      std::snprintf(buf, sizeof(buf), "%s%s(lag %.1f s)", h.lagging_sources.empty() ? "" : ", ",
                    EkfSourceName(sh.source), sh.lag_mean_s);
      h.lagging_sources += buf;
    }
  }
  char buf[160];
  if (!m.started) {
    h.reason = "no input yet";
  } else if (!m.have_imu && o.require_imu) {
    h.reason = "no IMU yet";
  } else if (o.require_imu && ToSeconds(m.now_us - m.last_imu_t_us) > o.converged_max_imu_age_s) {
    std::snprintf(buf, sizeof(buf), "IMU silent for %.2f s", ToSeconds(m.now_us - m.last_imu_t_us));
    h.reason = buf;
  } else if (!h.position_initialised) {
    h.reason = "no position yet: no GNSS fix passed the quality gate";
  } else if (!h.heading_initialised) {
    std::snprintf(buf, sizeof(buf), "no heading yet: drive %.1f m above %.1f m/s with GNSS",
                  o.heading_init_baseline_m, o.heading_init_min_speed_mps);
    h.reason = buf;
  } else if (s.integrity_alarm_t_us >= 0 &&
             ToSeconds(m.now_us - s.integrity_alarm_t_us) <= o.integrity_hold_s) {
    std::snprintf(buf, sizeof(buf),
                  "integrity: GNSS and the map-matched pose disagreed by %.1f m over %.0f s "
                  "(%d good fixes); re-localising",
                  s.integrity_offset_m, s.integrity_window_s, s.integrity_fixes);
    h.reason = buf;
  } else if (h.position_stddev_m > o.converged_max_position_stddev_m) {
    std::snprintf(buf, sizeof(buf), "position stddev %.2f m > %.2f m", h.position_stddev_m,
                  o.converged_max_position_stddev_m);
    h.reason = buf;
  } else if (h.heading_stddev_rad > o.converged_max_heading_stddev_rad) {
    std::snprintf(buf, sizeof(buf), "heading stddev %.3f rad > %.3f rad", h.heading_stddev_rad,
                  o.converged_max_heading_stddev_rad);
    h.reason = buf;
  }
  h.converged = h.reason.empty();
  return h;
}

}  // namespace autopilot::estimation
