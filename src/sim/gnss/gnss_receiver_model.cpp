// GNSS receiver error model. The bias is a first-order Gauss-Markov process per axis,
// b[k+1] = phi b[k] + sigma sqrt(1 - phi^2) w, phi = exp(-dt / tau), whose stationary sigma
// gives the open-sky CEP: for a circular 2D Gaussian, CEP = sigma sqrt(2 ln 2) = 1.1774 sigma.
// DOPs: Q = (G^T G)^-1 with G's rows [-line of sight (ENU), 1] (Kaplan & Hegarty, ch. 7).

#include "autopilot/sim/gnss_receiver_model.hpp"

#include <Eigen/Dense>
#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

namespace autopilot::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr int kGgaMaxSats = 12;  // NMEA 4.0 GGA prints at most 12 used satellites

// C/N0 grows with elevation, and a partly blocked sky attenuates what is still seen. Fit by eye
// to the NEO-M8N capture (tests/data/gnss_neo_m8n): 22-37 dB-Hz above 20 deg, low satellites
// often not tracked at all, about 14 of 23 in view used.
constexpr double kSnrNoiseDb = 3.0;
constexpr double kTrackedSnrDbhz = 16.0;
double MeanSnrDbhz(double elevation_rad, double visibility) {
  return 14.0 + 22.0 * std::sin(elevation_rad) - 6.0 * (1.0 - visibility);
}

bool InWindow(double t_s, double from_s, double for_s) {
  return from_s >= 0.0 && t_s >= from_s && t_s < from_s + for_s;
}

core::Status Range(const char* name, double v, double lo, double hi) {
  if (!(v >= lo && v <= hi)) {
    return core::InvalidArgumentError(std::string("gnss receiver: ") + name + " = " +
                                      std::to_string(v) + " is outside [" + std::to_string(lo) +
                                      ", " + std::to_string(hi) + "]");
  }
  return core::Status::Ok();
}

}  // namespace

core::Status GnssReceiverOptions::Validate() const {
  AUTOPILOT_RETURN_IF_ERROR(Range("origin_lat_deg", origin_lat_deg, -90.0, 90.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("origin_lon_deg", origin_lon_deg, -180.0, 180.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("origin_alt_m", origin_alt_m, -1000.0, 10000.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("geoid_separation_m", geoid_separation_m, -200.0, 200.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("horizontal_cep_m", horizontal_cep_m, 1e-3, 100.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("bias_time_constant_s", bias_time_constant_s, 1.0, 7200.0));
  AUTOPILOT_RETURN_IF_ERROR(
      Range("white_noise_m", white_noise_m, 0.0, horizontal_cep_m / 1.2 - 1e-9));
  AUTOPILOT_RETURN_IF_ERROR(Range("vertical_error_ratio", vertical_error_ratio, 0.5, 5.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("velocity_noise_mps", velocity_noise_mps, 0.0, 5.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("course_min_speed_mps", course_min_speed_mps, 0.0, 100.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("gps_satellites", gps_satellites, 0, 24));
  AUTOPILOT_RETURN_IF_ERROR(Range("glonass_satellites", glonass_satellites, 0, 24));
  AUTOPILOT_RETURN_IF_ERROR(Range("elevation_mask_deg", elevation_mask_deg, 0.0, 30.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("min_snr_used_dbhz", min_snr_used_dbhz, 0.0, 50.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("min_sats_for_fix", min_sats_for_fix, 4, 12));
  AUTOPILOT_RETURN_IF_ERROR(Range("outage_visibility", outage_visibility, 0.0, 1.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("reacquire_s", reacquire_s, 0.0, 600.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("multipath_rate_open_hz", multipath_rate_open_hz, 0.0, 10.0));
  AUTOPILOT_RETURN_IF_ERROR(
      Range("multipath_rate_blocked_hz", multipath_rate_blocked_hz, 0.0, 10.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("multipath_min_m", multipath_min_m, 0.0, multipath_max_m));
  AUTOPILOT_RETURN_IF_ERROR(Range("multipath_max_m", multipath_max_m, multipath_min_m, 100.0));
  AUTOPILOT_RETURN_IF_ERROR(
      Range("multipath_mean_duration_s", multipath_mean_duration_s, 1e-3, 600.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("time_known_s", time_known_s, 0.0, time_to_first_fix_s));
  AUTOPILOT_RETURN_IF_ERROR(Range("time_to_first_fix_s", time_to_first_fix_s, 0.0, 3600.0));
  AUTOPILOT_RETURN_IF_ERROR(Range("faults.silent_for_s", faults.silent_for_s, 0.0, 1e6));
  AUTOPILOT_RETURN_IF_ERROR(Range("faults.freeze_for_s", faults.freeze_for_s, 0.0, 1e6));
  AUTOPILOT_RETURN_IF_ERROR(Range("faults.jump_east_m", faults.jump_east_m, -1e5, 1e5));
  AUTOPILOT_RETURN_IF_ERROR(Range("faults.jump_north_m", faults.jump_north_m, -1e5, 1e5));
  AUTOPILOT_RETURN_IF_ERROR(Range("faults.delay_s", faults.delay_s, 0.0, 60.0));
  if (gps_satellites + glonass_satellites < min_sats_for_fix) {
    return core::InvalidArgumentError(
        "gnss receiver: fewer satellites than min_sats_for_fix: never a fix");
  }
  return core::Status::Ok();
}

GnssReceiverModel::GnssReceiverModel(GnssReceiverOptions options)
    : options_(std::move(options)),
      enu_(std::make_unique<GeographicLib::LocalCartesian>(
          options_.origin_lat_deg, options_.origin_lon_deg, options_.origin_alt_m)),
      rng_(options_.seed) {
  const double sigma_h = options_.horizontal_cep_m / std::sqrt(2.0 * std::log(2.0));
  sigma_bias_m_ =
      std::sqrt(std::max(0.0, sigma_h * sigma_h - options_.white_noise_m * options_.white_noise_m));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto add = [&](drivers::GnssSystem system, int first_prn, int pool, int count) {
    std::vector<int> prns(static_cast<std::size_t>(pool));
    std::iota(prns.begin(), prns.end(), first_prn);
    std::shuffle(prns.begin(), prns.end(), rng_);
    prns.resize(static_cast<std::size_t>(count));
    std::sort(prns.begin(), prns.end());
    for (int prn : prns) {
      Satellite s;
      s.system = system;
      s.prn = prn;
      // Uniform in sin(elevation): as much sky near the horizon as there is.
      s.elevation_deg = std::asin(0.02 + 0.96 * u(rng_)) / kDegToRad;
      s.azimuth_deg = 360.0 * u(rng_);
      s.azimuth_rate_degps = (u(rng_) < 0.5 ? -1.0 : 1.0) * (0.002 + 0.006 * u(rng_));
      // Buildings hide the sky from the horizon up: a visibility v leaves roughly the cone above
      // sin(elevation) = 1 - v open, with some scatter for gaps and facades.
      s.needed_visibility = std::clamp(
          1.1 * (1.0 - std::sin(s.elevation_deg * kDegToRad)) + 0.3 * (u(rng_) - 0.5), 0.0, 0.98);
      satellites_.push_back(s);
    }
  };
  add(drivers::GnssSystem::kGps, 1, 32, options_.gps_satellites);
  add(drivers::GnssSystem::kGlonass, 65, 24, options_.glonass_satellites);
  std::normal_distribution<double> n(0.0, 1.0);
  // Start in the stationary distribution: the first fix is as wrong as any other.
  bias_m_ =
      Eigen::Vector3d(n(rng_), n(rng_), n(rng_) * options_.vertical_error_ratio) * sigma_bias_m_;
}

GnssReceiverModel::~GnssReceiverModel() = default;

std::optional<GnssReceiverModel::Dops> GnssReceiverModel::Geometry(
    const std::vector<LineOfSight>& lines_of_sight) {
  // One receiver clock offset per constellation in use (GPS and GLONASS time differ).
  int clock_of_system[8];
  std::fill(std::begin(clock_of_system), std::end(clock_of_system), -1);
  int clocks = 0;
  for (const LineOfSight& l : lines_of_sight) {
    int& c = clock_of_system[static_cast<int>(l.system)];
    if (c < 0) c = clocks++;
  }
  const int unknowns = 3 + clocks;
  if (static_cast<int>(lines_of_sight.size()) < unknowns) return std::nullopt;
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(unknowns, unknowns);
  for (const LineOfSight& l : lines_of_sight) {
    Eigen::VectorXd g = Eigen::VectorXd::Zero(unknowns);
    g.head<3>() = -l.enu;
    g(3 + clock_of_system[static_cast<int>(l.system)]) = 1.0;
    h += g * g.transpose();
  }
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(h);
  if (!lu.isInvertible()) return std::nullopt;
  const Eigen::MatrixXd q = lu.inverse();
  if (q(0, 0) < 0.0 || q(1, 1) < 0.0 || q(2, 2) < 0.0) return std::nullopt;
  Dops d;
  d.hdop = std::sqrt(q(0, 0) + q(1, 1));
  d.vdop = std::sqrt(q(2, 2));
  d.pdop = std::sqrt(q(0, 0) + q(1, 1) + q(2, 2));
  return d;
}

GnssReceiverSample GnssReceiverModel::Step(const GnssTruth& truth) {
  const core::TimeUs t = truth.time_us;
  double visibility = truth.sky_visibility;
  if (!(visibility >= 0.0)) visibility = 0.0;  // NaN too
  visibility = std::min(visibility, 1.0);
  GnssReceiverSample out = Measure(truth, visibility);

  const GnssFaultOptions& f = options_.faults;
  if (f.delay_s > 0.0) {
    delayed_.push_back(std::move(out));
    // At 10 Hz, 60 s of delay is 600 epochs; the cap only guards against a runaway rate.
    while (delayed_.size() > 8192) delayed_.pop_front();
    const core::TimeUs due_us = t - core::FromSeconds(f.delay_s);
    std::optional<GnssReceiverSample> ready;
    while (!delayed_.empty() && delayed_.front().measured_time_us <= due_us) {
      ready = std::move(delayed_.front());
      delayed_.pop_front();
    }
    if (ready) {
      out = std::move(*ready);
    } else {
      out = GnssReceiverSample{};
      out.silent = true;
      out.measured_time_us = t;
    }
  }

  const double t_s = core::ToSeconds(t);
  if (InWindow(t_s, f.freeze_from_s, f.freeze_for_s) && last_output_) {
    out = *last_output_;
  } else if (!out.silent && !InWindow(t_s, f.silent_from_s, f.silent_for_s)) {
    last_output_ = out;
  }
  if (InWindow(t_s, f.silent_from_s, f.silent_for_s)) {
    out = GnssReceiverSample{};
    out.silent = true;
    out.measured_time_us = t;
  }
  out.fix.receive_time_us = t;
  return out;
}

GnssReceiverSample GnssReceiverModel::Measure(const GnssTruth& truth, double visibility) {
  const core::TimeUs t = truth.time_us;
  if (!start_us_) start_us_ = t;
  const double dt_s = last_us_ ? std::max(0.0, core::ToSeconds(t - *last_us_)) : 0.0;
  last_us_ = std::max(last_us_.value_or(t), t);
  const double elapsed_s = core::ToSeconds(t - *start_us_);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);

  // Every draw happens on every step, whatever the branch: runs that differ only in faults or
  // visibility stay on the same random sequence.
  const double phi = std::exp(-dt_s / options_.bias_time_constant_s);
  const double q = std::sqrt(1.0 - phi * phi);
  const Eigen::Vector3d w(n(rng_), n(rng_), n(rng_));
  bias_m_ =
      phi * bias_m_ +
      q * sigma_bias_m_ * Eigen::Vector3d(w.x(), w.y(), w.z() * options_.vertical_error_ratio);
  const Eigen::Vector3d white = Eigen::Vector3d(n(rng_), n(rng_), n(rng_)) * options_.white_noise_m;
  const Eigen::Vector3d white_scaled(white.x(), white.y(),
                                     white.z() * options_.vertical_error_ratio);
  const Eigen::Vector2d velocity_noise(n(rng_) * options_.velocity_noise_mps,
                                       n(rng_) * options_.velocity_noise_mps);
  const double mp_start = u(rng_), mp_size = u(rng_), mp_dir = u(rng_), mp_len = u(rng_),
               mp_up = n(rng_);

  // Multipath: a reflected signal pulls the solution by a few metres for a few seconds.
  if (multipath_left_s_ > 0.0) {
    multipath_left_s_ -= dt_s;
    if (multipath_left_s_ <= 0.0) multipath_m_.setZero();
  } else {
    const double rate_hz =
        options_.multipath_rate_open_hz +
        (options_.multipath_rate_blocked_hz - options_.multipath_rate_open_hz) * (1.0 - visibility);
    if (mp_start < 1.0 - std::exp(-rate_hz * dt_s)) {
      const double size_m = options_.multipath_min_m +
                            (options_.multipath_max_m - options_.multipath_min_m) * mp_size;
      const double dir_rad = 2.0 * kPi * mp_dir;
      multipath_m_ = Eigen::Vector3d(size_m * std::sin(dir_rad), size_m * std::cos(dir_rad),
                                     0.5 * size_m * mp_up);
      multipath_left_s_ =
          std::clamp(-options_.multipath_mean_duration_s * std::log(1.0 - mp_len), 1.0, 30.0);
      ++multipath_events_;
    }
  }

  // Satellites: where they are, which are tracked (SNR), which are used.
  const bool time_known = elapsed_s >= options_.time_known_s;
  std::vector<drivers::GnssSatellite> listed;
  std::vector<LineOfSight> all_los, used_los;
  for (const Satellite& s : satellites_) {
    const double snr_noise = n(rng_);
    const double az_deg = std::fmod(
        std::fmod(s.azimuth_deg + s.azimuth_rate_degps * elapsed_s, 360.0) + 360.0, 360.0);
    const double el_rad = s.elevation_deg * kDegToRad;
    const double az_rad = az_deg * kDegToRad;
    const Eigen::Vector3d los(std::cos(el_rad) * std::sin(az_rad),
                              std::cos(el_rad) * std::cos(az_rad), std::sin(el_rad));
    const bool above_mask = s.elevation_deg >= options_.elevation_mask_deg;
    // The open-sky reference: what this satellite gives without noise under a clear sky.
    if (above_mask && MeanSnrDbhz(el_rad, 1.0) >= options_.min_snr_used_dbhz) {
      all_los.push_back({s.system, los});
    }
    drivers::GnssSatellite sat;
    sat.system = s.system;
    sat.prn = s.prn;
    sat.elevation_deg = static_cast<int>(std::lround(s.elevation_deg));
    sat.azimuth_deg = static_cast<int>(std::lround(az_deg)) % 360;
    if (visibility >= s.needed_visibility) {
      const double snr = MeanSnrDbhz(el_rad, visibility) + kSnrNoiseDb * snr_noise;
      if (snr >= kTrackedSnrDbhz) {
        sat.snr_dbhz = static_cast<int>(std::lround(std::min(snr, 55.0)));
      }
    }
    sat.used = sat.snr_dbhz && above_mask && *sat.snr_dbhz >= options_.min_snr_used_dbhz;
    if (sat.used) used_los.push_back({s.system, los});
    if (time_known) listed.push_back(sat);
  }
  const std::optional<Dops> open = Geometry(all_los);
  const std::optional<Dops> now = Geometry(used_los);

  // Fix or not: cold start, outage, then reacquisition.
  const bool warm = elapsed_s >= options_.time_to_first_fix_s;
  const bool possible = warm && visibility >= options_.outage_visibility &&
                        static_cast<int>(used_los.size()) >= options_.min_sats_for_fix &&
                        now.has_value();
  if (!warm) {
    in_outage_ = false;
  } else if (!possible) {
    in_outage_ = true;
    good_since_us_.reset();
  } else if (in_outage_) {
    if (!good_since_us_) good_since_us_ = t;
    if (core::ToSeconds(t - *good_since_us_) >= options_.reacquire_s) in_outage_ = false;
  }
  const bool has_fix = possible && !in_outage_;

  GnssReceiverSample sample;
  sample.measured_time_us = t;
  drivers::GnssFix& fix = sample.fix;
  if (time_known) fix.unix_time_us = options_.utc_at_zero_us + t;
  fix.satellites = std::move(listed);
  fix.sats_in_view = static_cast<int>(fix.satellites.size());
  if (!has_fix) {
    for (drivers::GnssSatellite& s : fix.satellites) s.used = false;
    fix.quality = 0;
    fix.sats_used = 0;
    fix.rmc_status = 'V';
    fix.mode = 'N';
    fix.fix_type = 1;
    return sample;
  }

  // The error grows with the geometry's dilution relative to the open sky.
  const double scale = open ? std::clamp(now->hdop / open->hdop, 0.5, 20.0) : 1.0;
  Eigen::Vector3d error = scale * (bias_m_ + white_scaled) + multipath_m_;
  const GnssFaultOptions& f = options_.faults;
  if (f.jump_at_s >= 0.0 && core::ToSeconds(t) >= f.jump_at_s &&
      (f.jump_for_s <= 0.0 || core::ToSeconds(t) < f.jump_at_s + f.jump_for_s)) {
    error += Eigen::Vector3d(f.jump_east_m, f.jump_north_m, 0.0);
  }
  const Eigen::Vector3d reported = truth.position_enu_m + error;
  double lat = 0.0, lon = 0.0, h = 0.0;
  enu_->Reverse(reported.x(), reported.y(), reported.z(), lat, lon, h);

  sample.has_fix = true;
  sample.error_enu_m = error;
  fix.lat_deg = lat;
  fix.lon_deg = lon;
  fix.alt_msl_m = h - options_.geoid_separation_m;
  fix.geoid_separation_m = options_.geoid_separation_m;
  fix.quality = 1;
  fix.sats_used = std::min(static_cast<int>(used_los.size()), kGgaMaxSats);
  fix.hdop = now->hdop;
  fix.vdop = now->vdop;
  fix.pdop = now->pdop;
  fix.fix_type = 3;
  fix.rmc_status = 'A';
  fix.mode = 'A';
  const Eigen::Vector2d v = truth.velocity_enu_mps.head<2>() + velocity_noise;
  fix.speed_mps = v.norm();
  if (*fix.speed_mps >= options_.course_min_speed_mps) {
    double course = std::atan2(v.x(), v.y()) / kDegToRad;
    if (course < 0.0) course += 360.0;
    fix.course_deg = course >= 360.0 ? 0.0 : course;
  }
  return sample;
}

}  // namespace autopilot::sim
