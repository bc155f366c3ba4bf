#pragma once
// Simulated GNSS receiver (NEO-M8N-like): turns the true antenna position and velocity in the
// local ENU frame into the fix the receiver would report (or no fix), with its satellites in
// view, for drivers::EncodeNmeaEpoch to put on the wire.
// Units and frames: position ENU metres in the map frame anchored at the site origin (WGS84
// lat/lon in degrees, ellipsoidal height in metres), velocity ENU m/s, times in microseconds
// (sim time); reported altitude is above MSL (ellipsoidal height minus geoid_separation_m).
// Error model: per-axis first-order Gauss-Markov bias (time constant minutes) plus white noise,
// scaled by HDOP relative to open sky; HDOP, VDOP, PDOP from the geometry of the satellites in
// use; satellites drop out (no SNR, not used) as sky visibility falls, low ones first; multipath
// steps of several metres lasting seconds, more frequent at low visibility; outage below a
// visibility threshold or with fewer than min_sats_for_fix; cold start (no time, then time but
// no fix, until time_to_first_fix_s); fault injection (silent, frozen, jump, delay).
// Thread-safety: none; one model per simulated receiver, stepped from one thread.
// Determinism: all randomness from one std::mt19937_64 seeded from Options::seed; the same
// options and the same inputs give the same outputs.
// Edges: sky_visibility is clamped to [0, 1]; a time that does not advance is a zero step;
// Options must pass Validate() (the constructor does not check them).

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/drivers/nmea.hpp"

namespace GeographicLib {
class LocalCartesian;
}

namespace autopilot::sim {

// Windows are in sim seconds; a negative start disables the fault.
struct GnssFaultOptions {
  // Silent: no epoch at all (no bytes on the wire) in [silent_from_s, silent_from_s +
  // silent_for_s).
  double silent_from_s = -1.0;
  double silent_for_s = 0.0;
  // Frozen: in [freeze_from_s, freeze_from_s + freeze_for_s) every epoch repeats the last one
  // reported before the window, unchanged (UTC time included): a stuck receiver.
  double freeze_from_s = -1.0;
  double freeze_for_s = 0.0;
  // Jump: from jump_at_s the reported position is off by (jump_east_m, jump_north_m), for
  // jump_for_s seconds (<= 0: for the rest of the run).
  double jump_at_s = -1.0;
  double jump_east_m = 0.0;
  double jump_north_m = 0.0;
  double jump_for_s = 0.0;
  // Delay: every epoch comes out delay_s late, describing (and stamped with) the time it was
  // measured; nothing comes out during the first delay_s. Seconds, [0, 60].
  double delay_s = 0.0;
};

struct GnssReceiverOptions {
  std::uint64_t seed = 1;
  // Site origin of the ENU frame: WGS84 latitude, longitude (deg), ellipsoidal height (m).
  double origin_lat_deg = 0.0;  // [-90, 90]
  double origin_lon_deg = 0.0;  // [-180, 180]
  double origin_alt_m = 0.0;
  // Geoid undulation at the site (height above ellipsoid minus height above MSL), m, |.| < 200.
  double geoid_separation_m = 0.0;
  // UTC unix microseconds at sim time 0 (default 2023-11-14T22:13:20Z).
  core::TimeUs utc_at_zero_us = 1'700'000'000LL * core::kUsPerSecond;

  // Open-sky horizontal CEP (median radial error) of the reported position, m, (0, 100].
  double horizontal_cep_m = 2.5;
  // Correlation time of the wandering bias, s, [1, 7200].
  double bias_time_constant_s = 120.0;
  // Per-axis white noise from epoch to epoch, part of the CEP budget, m, [0, CEP / 1.2).
  double white_noise_m = 0.25;
  // Vertical error sigma over the horizontal per-axis sigma, [0.5, 5].
  double vertical_error_ratio = 1.6;
  // Per-axis velocity noise, m/s, [0, 5].
  double velocity_noise_mps = 0.03;
  // Below this reported speed the course is left empty (the receiver's static hold), m/s, >= 0.
  double course_min_speed_mps = 0.15;

  // Satellites above the horizon in open sky, per constellation, [0, 24] each.
  int gps_satellites = 13;
  int glonass_satellites = 10;
  double elevation_mask_deg = 5.0;  // not used below this elevation, deg, [0, 30]
  double min_snr_used_dbhz = 20.0;  // not used below this C/N0, dB-Hz, [0, 50]
  int min_sats_for_fix = 4;         // fewer used satellites: no fix, [4, 12]
  // Below this sky visibility the receiver has no fix at all, [0, 1].
  double outage_visibility = 0.15;
  // After an outage, conditions must be good for this long before the fix returns, s, >= 0.
  double reacquire_s = 2.0;

  // Multipath steps: rate at open sky and at visibility 0 (linear in between), per second, >= 0.
  double multipath_rate_open_hz = 1.0 / 1800.0;
  double multipath_rate_blocked_hz = 1.0 / 20.0;
  double multipath_min_m = 3.0;  // step size range, m, 0 <= min <= max <= 100
  double multipath_max_m = 10.0;
  double multipath_mean_duration_s = 5.0;  // exponential, clamped to [1, 30] s; > 0

  // Cold start: no UTC before time_known_s, no fix before time_to_first_fix_s (from the first
  // Step). 0 and 0: a hot receiver with a fix from the first epoch. s, 0 <= known <= ttff <= 3600.
  double time_known_s = 5.0;
  double time_to_first_fix_s = 26.0;

  GnssFaultOptions faults;
  core::Status Validate() const;
};

struct GnssTruth {
  core::TimeUs time_us = 0;  // sim time of the epoch
  Eigen::Vector3d position_enu_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_enu_mps = Eigen::Vector3d::Zero();
  double sky_visibility = 1.0;  // 1 open sky, 0 fully blocked (the world computes it)
};

struct GnssReceiverSample {
  bool silent = false;                // no epoch this time: send no bytes
  bool has_fix = false;               // fix.quality >= 1 with a position
  drivers::GnssFix fix;               // the receiver's report; receive_time_us = the step's time
  core::TimeUs measured_time_us = 0;  // sim time the report describes
  Eigen::Vector3d error_enu_m = Eigen::Vector3d::Zero();  // reported minus true, when has_fix
};

class GnssReceiverModel {
 public:
  explicit GnssReceiverModel(GnssReceiverOptions options);
  ~GnssReceiverModel();
  GnssReceiverModel(const GnssReceiverModel&) = delete;
  GnssReceiverModel& operator=(const GnssReceiverModel&) = delete;

  // One receiver epoch (call at the output rate, 1-10 Hz, with increasing times).
  GnssReceiverSample Step(const GnssTruth& truth);

  // Multipath steps started so far (for tests and telemetry).
  int multipath_events() const { return multipath_events_; }
  const GnssReceiverOptions& options() const { return options_; }

 private:
  struct Satellite {
    drivers::GnssSystem system;
    int prn;
    double elevation_deg;
    double azimuth_deg;
    double azimuth_rate_degps;
    double needed_visibility;  // blocked when the sky visibility is below this
  };
  struct LineOfSight {
    drivers::GnssSystem system;
    Eigen::Vector3d enu;  // unit vector from the receiver to the satellite
  };
  struct Dops {
    double hdop = 0.0, vdop = 0.0, pdop = 0.0;
  };

  GnssReceiverSample Measure(const GnssTruth& truth, double visibility);
  static std::optional<Dops> Geometry(const std::vector<LineOfSight>& lines_of_sight);

  GnssReceiverOptions options_;
  std::unique_ptr<GeographicLib::LocalCartesian> enu_;
  std::mt19937_64 rng_;
  std::vector<Satellite> satellites_;
  double sigma_bias_m_ = 0.0;  // per horizontal axis

  std::optional<core::TimeUs> start_us_;
  std::optional<core::TimeUs> last_us_;
  Eigen::Vector3d bias_m_ = Eigen::Vector3d::Zero();
  // Multipath step in progress.
  Eigen::Vector3d multipath_m_ = Eigen::Vector3d::Zero();
  double multipath_left_s_ = 0.0;
  int multipath_events_ = 0;
  std::optional<core::TimeUs> good_since_us_;  // conditions allow a fix since (outage recovery)
  bool in_outage_ = false;

  std::deque<GnssReceiverSample> delayed_;
  std::optional<GnssReceiverSample> last_output_;
};

}  // namespace autopilot::sim
