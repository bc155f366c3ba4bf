// RobotEkf's public side: the options check, construction, Reset, the input checks of each Add*
// before an input joins the history, and the estimate queries.

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iterator>
#include <string>
#include <utility>

#include "robot_ekf_internal.hpp"

namespace autopilot::estimation {

using namespace ekf_internal;

// ---------------------------------------------------------------------------------------------
// Options.

core::Status RobotEkf::Options::Validate() const {
  auto bad = [](const char* name, double v, const char* range) {
    char buf[160];
    std::snprintf(buf, sizeof(buf), "%s must be in %s, got %g", name, range, v);
    return core::InvalidArgumentError(buf);
  };
#define AP_CHECK(name, lo, hi, text)               \
  if (!InRange(static_cast<double>(name), lo, hi)) \
  return bad(#name, static_cast<double>(name), text)
  AP_CHECK(origin_lat_deg, -90.0, 90.0, "[-90, 90]");
  AP_CHECK(origin_lon_deg, -180.0, 180.0, "[-180, 180]");
  AP_CHECK(origin_alt_m, -1e4, 1e5, "[-1e4, 1e5]");
  AP_CHECK(max_predict_step_s, 1e-6, 0.1, "(0, 0.1]");
  AP_CHECK(gyro_stddev_radps, 1e-12, 1.0, "(0, 1]");
  AP_CHECK(imu_period_s, 1e-6, 1.0, "(0, 1]");
  AP_CHECK(gyro_bias_walk_radps_per_sqrt_s, 1e-12, 1.0, "(0, 1]");
  AP_CHECK(accel_noise_mps2, 1e-9, 100.0, "(0, 100]");
  AP_CHECK(position_walk_m_per_sqrt_s, 0.0, 10.0, "[0, 10]");
  AP_CHECK(initial_speed_stddev_mps, 1e-9, 100.0, "(0, 100]");
  AP_CHECK(initial_gyro_bias_stddev_radps, 1e-9, 10.0, "(0, 10]");
  AP_CHECK(uninitialised_heading_stddev_rad, 1e-3, 10.0, "(0, 10]");
  AP_CHECK(uninitialised_position_stddev_m, 1e-3, 1e7, "(0, 1e7]");
  AP_CHECK(max_delay_s, 1e-3, 60.0, "(0, 60]");
  AP_CHECK(max_future_s, 0.0, 60.0, "[0, 60]");
  AP_CHECK(lag_warn_s, 1e-6, max_delay_s, "(0, max_delay_s]");
  AP_CHECK(lag_filter_gain, 1e-6, 1.0, "(0, 1]");
  AP_CHECK(source_timeout_s, 1e-6, 600.0, "(0, 600]");
  AP_CHECK(max_history_inputs, 100, 1e6, "[100, 1e6]");
  AP_CHECK(gate_probability, 0.5 + 1e-9, 1.0 - 1e-12, "(0.5, 1)");
  AP_CHECK(gnss_min_fix_quality, 0, 9, "[0, 9]");
  AP_CHECK(gnss_min_satellites, 0, 64, "[0, 64]");
  AP_CHECK(gnss_max_hdop, 1e-9, 99.0, "(0, 99]");
  AP_CHECK(gnss_uere_m, 1e-9, 100.0, "(0, 100]");
  AP_CHECK(gnss_min_position_stddev_m, 1e-9, 100.0, "(0, 100]");
  AP_CHECK(gnss_antenna_x_m, -5.0, 5.0, "[-5, 5]");
  AP_CHECK(gnss_antenna_y_m, -5.0, 5.0, "[-5, 5]");
  AP_CHECK(gnss_velocity_stddev_mps, 1e-9, 10.0, "(0, 10]");
  AP_CHECK(gnss_jump_persist_fixes, 1, 1000, "[1, 1000]");
  AP_CHECK(gnss_jump_persist_s, 0.0, 600.0, "[0, 600]");
  AP_CHECK(gnss_jump_noise_factor, 1.0, 1e6, "[1, 1e6]");
  AP_CHECK(map_jump_persist_matches, 1, 1000, "[1, 1000]");
  AP_CHECK(map_jump_persist_s, 0.0, 600.0, "[0, 600]");
  AP_CHECK(map_jump_noise_factor, 1.0, 1e6, "[1, 1e6]");
  AP_CHECK(relative_nis_window, 0, kMaxRelativeNisWindow, "[0, 32]");
  AP_CHECK(relative_max_noise_scale, 1.0, 1e6, "[1, 1e6]");
  AP_CHECK(map_in_use_s, 1e-9, 600.0, "(0, 600]");
  AP_CHECK(integrity_window_s, 0.0, 60.0, "[0, 60]");
  AP_CHECK(integrity_alert_m, 0.0, 1000.0, "[0, 1000]");
  AP_CHECK(integrity_hold_s, 0.0, 60.0, "[0, 60]");
  AP_CHECK(gnss_bias_stddev_m, 0.0, 100.0, "[0, 100]");
  AP_CHECK(gnss_bias_time_constant_s, 1.0, 1e5, "[1, 1e5]");
  AP_CHECK(gnss_residual_stddev_m, 0.0, 100.0, "[0, 100]");
  AP_CHECK(heading_init_min_speed_mps, 1e-9, 50.0, "(0, 50]");
  AP_CHECK(heading_init_baseline_m, 1e-9, 1000.0, "(0, 1000]");
  AP_CHECK(mag_declination_rad, -kPi, kPi, "[-pi, pi]");
  AP_CHECK(mag_expected_norm_ut, 1e-9, 1000.0, "(0, 1000]");
  AP_CHECK(mag_norm_tolerance_ut, 1e-9, 1000.0, "(0, 1000]");
  AP_CHECK(mag_expected_inclination_rad, -kPi / 2, kPi / 2, "[-pi/2, pi/2]");
  AP_CHECK(mag_inclination_tolerance_rad, 1e-9, kPi, "(0, pi]");
  AP_CHECK(mag_heading_stddev_rad, 1e-9, kPi, "(0, pi]");
  AP_CHECK(mag_max_disagreement_rad, 1e-9, kPi, "(0, pi]");
  AP_CHECK(converged_max_position_stddev_m, 1e-9, 1e4, "(0, 1e4]");
  AP_CHECK(converged_max_heading_stddev_rad, 1e-9, kPi, "(0, pi]");
  AP_CHECK(converged_max_imu_age_s, 1e-9, 60.0, "(0, 60]");
  AP_CHECK(imu_timeout_s, 1e-6, 60.0, "(0, 60]");
  AP_CHECK(yaw_accel_noise_radps2, 1e-9, 100.0, "(0, 100]");
#undef AP_CHECK
  return core::Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// Construction, the inputs and the queries.

core::StatusOr<std::unique_ptr<RobotEkf>> RobotEkf::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  try {
    return std::unique_ptr<RobotEkf>(new RobotEkf(std::make_unique<Impl>(options)));
  } catch (const std::exception& e) {
    return core::InvalidArgumentError(std::string("RobotEkf: ") + e.what());
  }
}

RobotEkf::RobotEkf(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RobotEkf::~RobotEkf() = default;

const RobotEkf::Options& RobotEkf::options() const { return impl_->options; }

bool RobotEkf::Reset(int64_t t_us, const Vector6& state, const Matrix6& covariance) {
  if (!state.allFinite() || !covariance.allFinite() ||
      (covariance - covariance.transpose()).cwiseAbs().maxCoeff() > 1e-9) {
    return false;
  }
  const Eigen::SelfAdjointEigenSolver<Matrix6> es(covariance);
  if (es.eigenvalues().minCoeff() < -1e-12) return false;
  Impl& m = *impl_;
  m.events.clear();
  m.started = true;
  m.base = m.InitialState(t_us);
  // The GNSS bias keeps its prior (zero, gnss_bias_stddev_m), uncorrelated with the known pose.
  m.base.x.head<6>() = state;
  m.base.x(kYaw) = WrapAngleRad(state(kYaw));
  m.base.p.topLeftCorner<6, 6>() = covariance;
  m.base.position_initialised = true;
  m.base.heading_initialised = true;
  m.now_us = std::max(m.now_us, t_us);
  return true;
}

bool RobotEkf::AddImu(const ImuSample& s) {
  if (!std::isfinite(s.gyro_z_radps)) {
    ++impl_->health[Z(Index(EkfSource::kImu))].counters.received;
    ++impl_->health[Z(Index(EkfSource::kImu))].counters.rejected_quality;
    return false;
  }
  const bool ok = impl_->Add(s.t_us, s, EkfSource::kImu, true);
  if (ok) impl_->last_imu_t_us = std::max(impl_->last_imu_t_us, s.t_us);
  return ok;
}

bool RobotEkf::AddGnss(const GnssSample& s) {
  if (s.has_velocity) ++impl_->health[Z(Index(EkfSource::kGnssVelocity))].counters.received;
  return impl_->Add(s.t_us, s, EkfSource::kGnssPosition, false);
}

bool RobotEkf::AddRelativePose(const RelativePoseSample& s, EkfSource source) {
  if (source != EkfSource::kRelativePose && source != EkfSource::kVisualOdometry) {
    source = EkfSource::kRelativePose;
  }
  const bool finite = std::isfinite(s.dx_m) && std::isfinite(s.dy_m) && std::isfinite(s.dyaw_rad) &&
                      s.covariance.allFinite();
  // Symmetric up to rounding (a float message, a finite-difference covariance), positive
  // definite.
  const double scale = finite ? s.covariance.cwiseAbs().maxCoeff() : 0.0;
  bool good = finite && s.t1_us > s.t0_us &&
              ToSeconds(s.t1_us - s.t0_us) <= impl_->options.max_delay_s &&
              (s.covariance - s.covariance.transpose()).cwiseAbs().maxCoeff() <= 1e-6 * scale;
  RelativePoseSample sym = s;
  sym.covariance = 0.5 * (s.covariance + s.covariance.transpose());
  if (good) {
    const Eigen::LLT<Eigen::Matrix3d> llt(sym.covariance);
    good = llt.info() == Eigen::Success;
  }
  if (!good) {
    auto& c = impl_->health[static_cast<size_t>(Index(source))].counters;
    ++c.received;
    ++c.rejected_quality;
    return false;
  }
  return impl_->Add(s.t1_us, RelativeInput{sym, source}, source, false);
}

bool RobotEkf::AddSpeed(const SpeedSample& s) {
  if (!std::isfinite(s.speed_mps) || !(s.variance_m2ps2 > 0.0) ||
      !std::isfinite(s.variance_m2ps2)) {
    auto& c = impl_->health[Z(Index(EkfSource::kSpeed))].counters;
    ++c.received;
    ++c.rejected_quality;
    return false;
  }
  return impl_->Add(s.t_us, s, EkfSource::kSpeed, false);
}

bool RobotEkf::AddMapPose(const MapPoseSample& s) {
  const bool finite = std::isfinite(s.x_m) && std::isfinite(s.y_m) && std::isfinite(s.yaw_rad) &&
                      s.covariance.allFinite();
  const double scale = finite ? s.covariance.cwiseAbs().maxCoeff() : 0.0;
  bool good =
      finite && (s.covariance - s.covariance.transpose()).cwiseAbs().maxCoeff() <= 1e-6 * scale;
  MapPoseSample sym = s;
  sym.covariance = 0.5 * (s.covariance + s.covariance.transpose());
  if (good) good = Eigen::LLT<Eigen::Matrix3d>(sym.covariance).info() == Eigen::Success;
  if (!good) {
    auto& c = impl_->health[Z(Index(EkfSource::kMapMatch))].counters;
    ++c.received;
    ++c.rejected_quality;
    return false;
  }
  sym.yaw_rad = WrapAngleRad(sym.yaw_rad);
  return impl_->Add(s.t_us, sym, EkfSource::kMapMatch, false);
}

bool RobotEkf::AddPosePrior(const PosePriorSample& s) {
  const bool good = std::isfinite(s.x_m) && std::isfinite(s.y_m) &&
                    std::isfinite(s.position_stddev_m) && s.position_stddev_m > 0.0 &&
                    (!s.has_yaw || (std::isfinite(s.yaw_rad) && std::isfinite(s.yaw_stddev_rad) &&
                                    s.yaw_stddev_rad > 0.0));
  if (!good) {
    auto& c = impl_->health[Z(Index(EkfSource::kPosePrior))].counters;
    ++c.received;
    ++c.rejected_quality;
    return false;
  }
  PosePriorSample w = s;
  if (w.has_yaw) w.yaw_rad = WrapAngleRad(w.yaw_rad);
  return impl_->Add(s.t_us, w, EkfSource::kPosePrior, false);
}

EkfEstimate RobotEkf::Estimate(int64_t t_us) const {
  Impl& m = *impl_;
  if (!m.started || t_us < m.base.t_us) return EkfEstimate{};
  auto it = std::upper_bound(m.events.begin(), m.events.end(), t_us,
                             [](int64_t t, const Event& e) { return t < e.t_us; });
  FilterState s = it == m.events.begin() ? m.base : std::prev(it)->post;
  m.PredictTo(s, t_us);
  return m.ToEstimate(s);
}

void RobotEkf::AdvanceTo(int64_t now_us) {
  Impl& m = *impl_;
  m.have_clock = true;
  if (!m.started) return;
  m.now_us = std::max(m.now_us, now_us);
  m.Prune();
}

EkfEstimate RobotEkf::Latest() const {
  if (!impl_->started) return EkfEstimate{};
  return impl_->ToEstimate(impl_->Newest());
}

}  // namespace autopilot::estimation
