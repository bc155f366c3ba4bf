#pragma once
// The robot's state estimator: an extended Kalman filter (MRPT CKalmanFilterCapable) that fuses
// the IMU gyro, GNSS position and velocity, ICP / visual relative motion, wheel speed and a
// checked magnetometer heading into a planar state with covariance, and says how good it is.
//
// State (6): x_m, y_m (ENU metres from the site origin, frame `map`), yaw_rad (base_link x axis
// counter-clockwise from east, kept in (-pi, pi]), speed_mps (forward speed along base_link x,
// signed), yaw_rate_radps (bias-corrected gyro z, the rate used by the last prediction),
// gyro_bias_radps (additive bias of the gyro z reading); inside the filter two more, the GNSS
// receiver's position bias east and north (m, see gnss_bias_stddev_m; reported in EkfEstimate, not
// part of the public state vector). Accelerations are not in the state: the
// MPU9250's accelerometer is too noisy to help a 1:10 car at these speeds, so speed is a random
// walk driven by `accel_noise_mps2`.
//
// Motion model (unicycle; the kinematic bicycle reduces to it at the rear axle once the yaw rate
// is measured by the gyro instead of derived from the steering angle), over dt with the gyro
// reading g held from the last IMU sample:
//   w = g - b;  x += v dt cos(yaw + w dt/2);  y += v dt sin(yaw + w dt/2);  yaw += w dt;
//   v' = v;  r' = w;  b' = b   (+ process noise, see Options);
//   GNSS bias: first-order Gauss-Markov, g' = exp(-dt / tau) g (+ noise keeping it stationary).
// Prediction runs in steps of at most `max_predict_step_s` (0.01 s: 100 Hz). Without a gyro
// sample for `imu_timeout_s` (IMU lost, or none on the robot) the model falls back to constant
// turn rate: w = r, r' = r + noise (`yaw_accel_noise_radps2`), so ICP / VO keep the yaw going.
//
// Measurements (each with its own sample time; h(x) in brackets):
//   GNSS position   lat/lon -> ENU via GeographicLib::LocalCartesian [antenna position + bias],
//   GNSS velocity   speed + course (NMEA: clockwise from true north) -> ENU velocity
//                   [v cos yaw, v sin yaw],
//   relative pose   ICP / visual odometry increment over [t0, t1] in the base_link frame at t0,
//                   fused at t1 as the mean velocity over the interval assuming constant v and
//                   yaw rate: [v T sinc-arc terms, r T] (see README); covariance from the source,
//   speed           wheel / motor speed [v],
//   magnetometer    heading from the level-assumed field [yaw], only after the heading is
//                   initialised and when field norm, inclination and disagreement pass.
// Every update is Mahalanobis-gated (chi-square, per source) and counted.
//
// Late and out-of-order measurements: a history of every input of the last `max_delay_s` with
// the filter state after each is kept; a measurement older than the newest one is inserted at its
// sample time and the inputs after it are re-applied (exact: the result equals in-order fusion).
// "Now" is the newest of AdvanceTo() (the shell's clock, call it every cycle) and the newest IMU
// sample time; with neither, the newest sample of any kind. A source's lag is `now - t_us` at
// arrival; it is tracked per source (running mean) and reported; samples older than `max_delay_s`
// are counted `too_old` and dropped, samples more than `max_future_s` ahead of now are counted
// `rejected_clock` and dropped. The filter never stops.
//
// Heading without a trusted magnetometer: the yaw is unknown until the robot has moved at least
// `heading_init_baseline_m` with GNSS speed above `heading_init_min_speed_mps`; then it is set
// from the GNSS course (or from the bearing between fixes when the receiver gives no velocity),
// turned by pi when the speed estimate (wheel speed) says the robot is reversing, and only then
// can the filter be converged. Position: set from the first GNSS fix that passes
// the quality gate, or by Reset().
//
// Thread-safety: not thread-safe, const methods included (Estimate() runs the filter on scratch
// state); one instance per thread (the ekf task owns it; others read its published estimate).
// Edges: non-finite fields, a non-positive or non-finite variance, or a bad interval give
// `rejected_quality` and are skipped; nothing throws (an MRPT exception inside the filter is
// caught, counted in `Health().internal_errors` and the filter is reset to its last good state).

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::estimation {

// One IMU reading (MPU9250 through the Mega link). Only gyro z drives the filter; the
// magnetometer goes through the heading checks. Axes in base_link (x forward, y left, z up).
struct ImuSample {
  int64_t t_us = 0;  // Sample time, microseconds.
  double gyro_z_radps = 0.0;
  double accel_x_mps2 = 0.0;  // Not used by the filter (documented above); kept for logging.
  double accel_y_mps2 = 0.0;
  double accel_z_mps2 = 0.0;
  bool has_mag = false;   // True when mag_*_ut hold a reading of this sample time.
  double mag_x_ut = 0.0;  // Magnetic field, microtesla, calibrated (hard/soft iron removed).
  double mag_y_ut = 0.0;
  double mag_z_ut = 0.0;
};

// One GNSS epoch (GGA + RMC merged by the driver shell).
struct GnssSample {
  int64_t t_us = 0;      // Sample (fix) time, microseconds, on the robot's clock.
  double lat_deg = 0.0;  // WGS84.
  double lon_deg = 0.0;
  double alt_m = 0.0;   // Height above the ellipsoid; only used by the ENU conversion.
  int fix_quality = 0;  // GGA quality: 0 invalid, 1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float, 6 DR.
  int satellites = 0;   // Satellites used.
  double hdop = 99.0;
  bool has_rmc = false;    // True when rmc_valid / rmc_mode below come from an RMC sentence.
  bool rmc_valid = false;  // RMC status 'A'.
  // RMC mode: 'A' autonomous, 'D' differential, 'E' estimated, 'N' not valid; '\0' when the
  // sentence has no mode field (NMEA < 2.3): then only rmc_valid is checked.
  char rmc_mode = '\0';
  bool has_velocity = false;  // True when speed_mps / course_rad are valid.
  double speed_mps = 0.0;     // Ground speed, >= 0.
  double course_rad = 0.0;    // Course over ground, clockwise from true north, [0, 2 pi).
  // Receiver-reported 1-sigma horizontal position error, m; <= 0 when unknown (then HDOP times
  // Options::gnss_uere_m is used).
  double position_stddev_m = 0.0;
};

// A relative motion of base_link between two sample times (ICP lidar odometry, visual odometry):
// the pose at t1 expressed in base_link at t0.
struct RelativePoseSample {
  int64_t t0_us = 0;
  int64_t t1_us = 0;  // > t0_us.
  double dx_m = 0.0;
  double dy_m = 0.0;
  double dyaw_rad = 0.0;
  // Covariance of (dx_m, dy_m, dyaw_rad): m^2, m*rad, rad^2; symmetric positive definite.
  // Symmetric up to rounding (1e-6 relative; symmetrised on input).
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity() * 1e-2;
};

// Forward speed of base_link from the wheel encoder / motor model.
struct SpeedSample {
  int64_t t_us = 0;
  double speed_mps = 0.0;        // Signed: negative when reversing.
  double variance_m2ps2 = 0.01;  // (m/s)^2, > 0.
};

// An absolute pose of base_link in the map frame: the lidar scan matched against the map's
// walls (MapMatcher). Its covariance says which directions the walls pin down (a lone wall
// leaves the direction along it loose).
struct MapPoseSample {
  int64_t t_us = 0;
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // x, y, yaw; symmetric PD.
};

// Where the robot is told it stands: its known start place, an operator's "initial pose" (Nav2's
// /initialpose). It replaces the position (and the heading, when has_yaw) with this honest
// covariance, whatever the filter had: a prior for map matching to take over from, not a
// measurement to average with. The GNSS bias keeps its estimate, uncorrelated with the new
// position.
struct PosePriorSample {
  int64_t t_us = 0;
  double x_m = 0.0;  // base_link in the map frame
  double y_m = 0.0;
  double position_stddev_m = 5.0;  // per axis, > 0
  bool has_yaw = false;
  double yaw_rad = 0.0;
  double yaw_stddev_rad = 0.5;  // > 0 when has_yaw
};

// Measurement sources, for counters and health. kRelativePose is ICP, kVisualOdometry the
// generic relative-motion input of the same type.
enum class EkfSource : int {
  kImu = 0,
  kGnssPosition,
  kGnssVelocity,
  kRelativePose,
  kVisualOdometry,
  kSpeed,
  kMagnetometer,
  kMapMatch,
  kPosePrior,
};
inline constexpr int kEkfSourceCount = 9;
const char* EkfSourceName(EkfSource source);  // "imu", "gnss_position", ...

// Per-source counters. The arrival counters of a GNSS epoch (too_old, out_of_order,
// rejected_clock) are kept on kGnssPosition; kGnssVelocity counts received and its own outcomes.
struct EkfSourceCounters {
  int64_t received = 0;
  int64_t accepted = 0;          // Fused.
  int64_t gated = 0;             // Failed the chi-square gate.
  int64_t too_old = 0;           // Older than max_delay_s (or than the history) on arrival.
  int64_t out_of_order = 0;      // Older than the newest input: fused by re-propagation.
  int64_t rejected_quality = 0;  // Failed a quality check (GNSS gate, magnetometer checks, NaN).
  int64_t rejected_clock = 0;    // Sample time too far in the future.
  int64_t jump_reaccepted = 0;   // GNSS, map match: a persistent jump taken, noise inflated.
};

// The larger axis of a position covariance as a standard deviation, m (EkfHealth's
// position_stddev_m; what sizes a map match's search window).
double LargerAxisStddevM(const Eigen::Matrix2d& position_covariance);

// What the filter knows at one time.
struct EkfEstimate {
  bool valid = false;  // False before any input, or when t is older than the history.
  int64_t t_us = 0;
  double x_m = 0.0;  // ENU map frame.
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double speed_mps = 0.0;
  double yaw_rate_radps = 0.0;
  double gyro_bias_radps = 0.0;
  // Order: x, y, yaw, speed, yaw_rate, gyro_bias.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
  // The GNSS receiver's estimated position bias (east, north, m; fix = antenna + bias) and its
  // covariance.
  Eigen::Vector2d gnss_bias_m = Eigen::Vector2d::Zero();
  Eigen::Matrix2d gnss_bias_covariance = Eigen::Matrix2d::Zero();
  bool position_initialised = false;
  bool heading_initialised = false;
};

struct EkfSourceHealth {
  EkfSource source = EkfSource::kImu;
  EkfSourceCounters counters;
  bool in_use = false;  // Accepted a sample within source_timeout_s (+ its mean lag) of now.
  int64_t last_accepted_t_us = 0;  // 0 when never.
  double last_nis = 0.0;           // Normalised innovation squared of the last gated test.
  double last_nis_ratio = 0.0;     // last_nis / its gate threshold; > 1 means gated.
  double lag_mean_s = 0.0;         // Running mean of now - t_us on arrival.
  bool lagging = false;            // lag_mean_s > Options::lag_warn_s.
};

struct EkfHealth {
  bool converged = false;
  std::string reason;  // Why not converged ("no heading yet: ..."); empty when converged.
  double position_stddev_m = 0.0;  // sqrt of the largest eigenvalue of the x/y covariance.
  double heading_stddev_rad = 0.0;
  bool position_initialised = false;
  bool heading_initialised = false;
  int64_t now_us = 0;                                    // The filter's now (see the file comment).
  std::array<EkfSourceHealth, kEkfSourceCount> sources;  // Index: static_cast<size_t>(EkfSource).

  int64_t repropagations = 0;  // Inputs re-applied because of out-of-order arrivals.
  // Times the integrity check found GNSS and the map disagreeing (Options::integrity_window_s);
  // the latest holds `reason` at "integrity: ..." for integrity_hold_s.
  int64_t integrity_alarms = 0;
  // Windows in which the GNSS disagreed as much with a lock it had confirmed before: the GNSS is
  // taken to be wrong (a jump), the map keeps the estimate.
  int64_t integrity_gnss_distrusted = 0;
  // Persistent map-match jumps refused because the GNSS's recent fixes lie nearer the estimate
  // than the pose the matcher jumps to (a parallel road, a facade like another).
  int64_t map_jumps_refused = 0;
  int64_t internal_errors = 0;
  // "gnss_position(lag 10.2 s), ..." for lagging sources; empty when none.
  std::string lagging_sources;
};

class RobotEkf {
 public:
  struct Options {
    // Site origin of the ENU map frame (maps/<site> settings). Latitude [-90, 90], longitude
    // [-180, 180], height m.
    double origin_lat_deg = 0.0;
    double origin_lon_deg = 0.0;
    double origin_alt_m = 0.0;

    // Prediction step, s, (0, 0.1]. Longer gaps are split into steps of this length.
    double max_predict_step_s = 0.01;
    // Gyro z white noise per sample, rad/s, (0, 1]; the yaw noise grows as gyro_stddev^2 *
    // imu_period * dt.
    double gyro_stddev_radps = 0.005;
    // Nominal IMU sample period, s, (0, 1].
    double imu_period_s = 0.01;
    // Gyro bias random walk, rad/s/sqrt(s), (0, 1].
    double gyro_bias_walk_radps_per_sqrt_s = 1e-4;
    // Speed random walk (unmodelled acceleration), m/s^2 per sqrt(Hz) style: var += a^2 dt,
    // (0, 100].
    double accel_noise_mps2 = 1.0;
    // Extra position random walk (model error, slip), m/sqrt(s), [0, 10].
    double position_walk_m_per_sqrt_s = 0.01;
    // Initial standard deviations, [m, rad, m/s, rad/s, rad/s] > 0.
    double initial_speed_stddev_mps = 0.5;
    double initial_gyro_bias_stddev_radps = 0.02;
    double uninitialised_heading_stddev_rad = 3.0;
    double uninitialised_position_stddev_m = 1000.0;

    // History for late measurements, s, (0, 60]. Samples older than this on arrival are dropped.
    double max_delay_s = 12.0;
    // Samples more than this ahead of now are dropped (clock ahead), s, [0, 60].
    double max_future_s = 1.0;
    // Mean lag above which a source is reported lagging, s, (0, max_delay_s].
    double lag_warn_s = 1.0;
    // Weight of a new lag in the running mean, (0, 1].
    double lag_filter_gain = 0.1;
    // A source counts as in use when it was accepted within this, s, (0, 600].
    double source_timeout_s = 2.0;
    // Most inputs kept in the history, [100, 1e6].
    int max_history_inputs = 20000;

    // Chi-square gate probability, (0.5, 1). 0.999 -> 13.8 for 2 dof.
    double gate_probability = 0.999;

    // GNSS quality gate.
    int gnss_min_fix_quality = 1;            // [0, 9]; 6 (dead reckoning) is always rejected.
    int gnss_min_satellites = 5;             // [0, 64].
    double gnss_max_hdop = 5.0;              // (0, 99].
    bool gnss_reject_estimated_mode = true;  // Reject RMC mode 'E' and 'N' and status 'V'.
    // Position error per unit HDOP, m, (0, 100]. ~2.5 m CEP for the Neo-M8N at HDOP 1.
    double gnss_uere_m = 2.5;
    // Floor of the GNSS position standard deviation, m, (0, 100].
    double gnss_min_position_stddev_m = 0.5;
    // GNSS antenna in base_link, m, [-5, 5].
    double gnss_antenna_x_m = 0.0;
    double gnss_antenna_y_m = 0.0;
    // GNSS velocity noise per axis, m/s, (0, 10]. Doppler: the NEO-M8N's speed accuracy is
    // 0.05 m/s; 0.1 allows for its course at walking speed. Unlike the position it has no
    // wandering bias, so the speed it gives is the one reference a car without a wheel encoder
    // has wherever the lidar sees too little.
    double gnss_velocity_stddev_mps = 0.1;
    // Jump handling: after this many consecutive gated fixes spanning at least
    // gnss_jump_persist_s, the jump is accepted: the position covariance is inflated by the
    // innovation and the fix is fused with its noise scaled by gnss_jump_noise_factor.
    int gnss_jump_persist_fixes = 5;      // [1, 1000].
    double gnss_jump_persist_s = 3.0;     // [0, 600].
    double gnss_jump_noise_factor = 4.0;  // [1, 1e6] (variance factor).

    // The receiver's error is mostly a bias that wanders over minutes (multipath, atmosphere,
    // orbit: a Gauss-Markov time constant ~120 s for the NEO-M8N), not noise: 5 fixes a second
    // fused as independent would pull the estimate onto the bias. So the bias is a state: per
    // axis, stationary standard deviation gnss_bias_stddev_m (0: no bias state, every fix's
    // error white), time constant gnss_bias_time_constant_s. Where a map match pins the pose,
    // the difference to the fixes is the bias: it is learnt there and carried, decaying, along
    // ways where nothing else says where the robot is.
    // What a fix has over the bias is fused with the larger of: what its standard deviation
    // leaves over the bias, gnss_min_position_stddev_m, and gnss_residual_stddev_m. That
    // residual is not white either: multipath beside buildings moves the fixes 3-10 m for
    // seconds. Fused at 5 Hz as white it would be learnt into the bias within a second or two
    // and carried away from the buildings; inflated by sqrt(correlation time x rate), ~2 m x
    // sqrt(5 s x 5 Hz) = 10 m, the bias follows only what persists for tens of seconds. 0: no
    // floor (white fixes, as in a synthetic test).
    double gnss_bias_stddev_m = 2.0;           // [0, 100].
    double gnss_bias_time_constant_s = 120.0;  // [1, 1e5].
    double gnss_residual_stddev_m = 10.0;      // [0, 100].

    // Map matching. A match that disagrees with the filter is gated; map_jump_persist_matches
    // consecutive gated matches spanning map_jump_persist_s are taken as above (the filter was
    // off: a GNSS bias, a start beside a building). While a match was accepted within
    // map_in_use_s, GNSS jumps are not re-accepted (the map is the better reference). A jump
    // the GNSS can resolve and contradicts (the integrity window's fixes nearer the estimate
    // than the jumped-to pose) is refused and counted (EkfHealth::map_jumps_refused).
    int map_jump_persist_matches = 3;    // [1, 1000].
    double map_jump_persist_s = 1.0;     // [0, 600].
    double map_jump_noise_factor = 4.0;  // [1, 1e6] (variance factor).
    double map_in_use_s = 5.0;           // (0, 600].
    // The integrity check, in the spirit of RAIM: the good fixes' offsets from the estimate
    // over integrity_window_s, while the map is in use. Their mean off by more than
    // integrity_alert_m, and by more than 3 sigma of what the fixes, the bias and the estimate
    // allow, says the two references disagree. On a lock the GNSS has confirmed (its window's
    // mean within half the alert limit since the lock began) the GNSS is the one wrong (a jump,
    // a datum shift): counted, the map keeps the estimate. On a lock it never confirmed (a
    // first fix from multipath, a facade like another) the estimate is not to be trusted: it
    // moves onto the fixes' mean with a position covariance that covers the disagreement (so
    // the next map matches search a window holding both places), the bias starts over, and
    // Health() is not converged for integrity_hold_s with an "integrity:" reason (the
    // supervisor stops). The simulated receiver's multipath is 3-10 m for ~5 s.
    double integrity_window_s = 10.0;  // [0, 60]; 0 turns the check off
    double integrity_alert_m = 12.0;   // [0, 1000]
    double integrity_hold_s = 2.0;     // [0, 60]

    // Relative poses (lidar and visual odometry) persistently farther off than their covariance
    // says: the mean NIS of a source's last relative_nis_window samples (with the covariance it
    // reported) over its 3 degrees of freedom scales that covariance, between 1 and
    // relative_max_noise_scale (covariance matching). The X4's ICP runs at a mean of ~4.3 for
    // its translation's 2 (in the simulator and on the real MRPT sena log alike). A person walking
    // 1 m behind the car at its speed holds ICP still (0.003 m a scan against 0.11 m, reported as
    // 0.03 m sure): fused at face value, each of 7 scans a second pulled the speed 7-13 % low.
    // The mean NIS calls that a ~4x overconfidence and still let it pull 5 %; a bias shows in
    // the mean of the whitened innovations instead: n |mean|^2, chi-square with 3 degrees of
    // freedom for an honest source, n times the NIS for one off the same way every scan. Past
    // its 99.9 % point (16.3) times the scatter the mean NIS shows (mean / 3, at least 1) it
    // scales the covariance by itself over 3. It cannot tell a biased source from a filter off
    // the same way (a speed wrong for seconds): the GNSS Doppler is what keeps that apart. 0
    // samples: off.
    int relative_nis_window = 14;             // [0, 32] (2 s of the X4's 7 Hz).
    double relative_max_noise_scale = 100.0;  // [1, 1e6].

    // Heading initialisation from GNSS.
    double heading_init_min_speed_mps = 1.0;  // (0, 50].
    double heading_init_baseline_m = 5.0;     // (0, 1000].

    // Magnetometer: heading = pi/2 - declination - atan2(my, mx) (level robot).
    bool use_magnetometer = true;
    // A reading that passes the norm and inclination checks sets an uninitialised heading (a
    // calibrated magnetometer: the heading is known at rest). False: only GNSS initialises it.
    bool mag_initialises_heading = false;
    double mag_declination_rad = 0.0;             // East positive, [-pi, pi].
    double mag_expected_norm_ut = 48.0;           // (0, 1000]. Site value (WMM).
    double mag_norm_tolerance_ut = 8.0;           // (0, 1000].
    double mag_expected_inclination_rad = 1.13;   // Downward positive, [-pi/2, pi/2]. Site (WMM).
    double mag_inclination_tolerance_rad = 0.15;  // (0, pi].
    double mag_heading_stddev_rad = 0.1;          // (0, pi].
    double mag_max_disagreement_rad = 0.5;        // (0, pi]. Against the filter's yaw.

    // Convergence thresholds for Health().
    double converged_max_position_stddev_m = 3.0;   // (0, 1e4].
    double converged_max_heading_stddev_rad = 0.2;  // (0, pi].
    double converged_max_imu_age_s = 0.5;           // (0, 60]. IMU silent longer: not converged.
    // Robots without an IMU (or logs without one) set this false: no IMU is then not a reason.
    bool require_imu = true;
    // Gyro older than this: constant-turn-rate prediction, s, (0, 60].
    double imu_timeout_s = 0.1;
    // Yaw-rate random walk of the constant-turn-rate model, rad/s^2 per sqrt(Hz), (0, 100].
    double yaw_accel_noise_radps2 = 1.0;

    core::Status Validate() const;
  };

  // Fails with the reason when `options` is invalid.
  static core::StatusOr<std::unique_ptr<RobotEkf>> Create(const Options& options);
  ~RobotEkf();
  RobotEkf(const RobotEkf&) = delete;
  RobotEkf& operator=(const RobotEkf&) = delete;

  // Sets a known state (simulation start, indoor start, tests): position and heading count as
  // initialised; the history is cleared. `state` is x, y, yaw, speed, yaw_rate, gyro_bias;
  // `covariance` must be symmetric positive semi-definite (else ignored and false returned).
  bool Reset(int64_t t_us, const Eigen::Matrix<double, 6, 1>& state,
             const Eigen::Matrix<double, 6, 6>& covariance);

  // Inputs. Each returns true when the sample was fused (or, for the IMU, applied); false when it
  // was gated, rejected or dropped (see Health() counters for which).
  bool AddImu(const ImuSample& sample);
  bool AddGnss(const GnssSample& sample);  // Position, then velocity when has_velocity.
  bool AddRelativePose(const RelativePoseSample& sample,
                       EkfSource source = EkfSource::kRelativePose);
  bool AddSpeed(const SpeedSample& sample);
  bool AddMapPose(const MapPoseSample& sample);
  bool AddPosePrior(const PosePriorSample& sample);
  // The shell's clock (steady on the robot, virtual in simulation/replay), once per cycle: makes
  // lag and IMU silence measurable. Predicts nothing by itself; never moves now backwards.
  void AdvanceTo(int64_t now_us);

  // State and covariance predicted to t_us (held gyro). Valid for t_us from the start of the
  // history on; a time inside the history gives the filter's estimate at that time then.
  EkfEstimate Estimate(int64_t t_us) const;
  // The estimate at the newest input time.
  EkfEstimate Latest() const;
  EkfHealth Health() const;
  // Converts a geodetic position to the ENU map frame of the origin.
  Eigen::Vector2d ToEnu(double lat_deg, double lon_deg, double alt_m = 0.0) const;

  const Options& options() const;

  // Pure model functions, exposed for tests. State order as in EkfEstimate.
  using Vector6 = Eigen::Matrix<double, 6, 1>;
  using Matrix6 = Eigen::Matrix<double, 6, 6>;
  static Vector6 Motion(const Vector6& x, double gyro_z_radps, double dt_s);
  static Matrix6 MotionJacobian(const Vector6& x, double gyro_z_radps, double dt_s);
  // The constant-turn-rate model used without a recent gyro sample, and its Jacobian.
  static Vector6 MotionWithoutGyro(const Vector6& x, double dt_s);
  static Matrix6 MotionWithoutGyroJacobian(const Vector6& x, double dt_s);
  // Relative-pose model: base_link increment over T_s from the state's speed and yaw rate.
  static Eigen::Vector3d RelativeModel(const Vector6& x, double T_s);
  static Eigen::Matrix<double, 3, 6> RelativeJacobian(const Vector6& x, double T_s);
  // GNSS antenna position in map.
  static Eigen::Vector2d GnssPositionModel(const Vector6& x, double antenna_x_m,
                                           double antenna_y_m);
  static Eigen::Matrix<double, 2, 6> GnssPositionJacobian(const Vector6& x, double antenna_x_m,
                                                          double antenna_y_m);
  // ENU velocity of base_link.
  static Eigen::Vector2d VelocityModel(const Vector6& x);
  static Eigen::Matrix<double, 2, 6> VelocityJacobian(const Vector6& x);

 private:
  struct Impl;
  explicit RobotEkf(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::estimation
