#pragma once
// What the robot_ekf*.cpp files share (private to estimation_robot): the state indices, the
// update record, the MRPT filter adapter, the history's event and state types, and RobotEkf::Impl.

#include <mrpt/bayes/CKalmanFilterCapable.h>

#include <Eigen/Core>
#include <GeographicLib/LocalCartesian.hpp>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <numbers>
#include <optional>
#include <variant>
#include <vector>

#include "autopilot/core/angles.hpp"
#include "autopilot/estimation/robot_ekf.hpp"

namespace autopilot::estimation {
namespace ekf_internal {

using Vector6 = RobotEkf::Vector6;
using Matrix6 = RobotEkf::Matrix6;

inline constexpr double kPi = std::numbers::pi;
inline constexpr int kX = 0, kY = 1, kYaw = 2, kV = 3, kR = 4, kB = 5;
inline constexpr int kMaxRelativeNisWindow = 32;  // Options::relative_nis_window at most
// The filter's own state appends the GNSS receiver's bias (east, north, m) to the public six.
inline constexpr int kGe = 6, kGn = 7, kN = 8;
using Vector8 = Eigen::Matrix<double, kN, 1>;
using Matrix8 = Eigen::Matrix<double, kN, kN>;

// Angles into (-pi, pi] (the state's yaw, yaw innovations).
using core::WrapAngleRad;

inline size_t Z(int i) { return static_cast<size_t>(i); }

inline bool InRange(double v, double lo, double hi) {
  return std::isfinite(v) && v >= lo && v <= hi;
}

inline double ToSeconds(int64_t us) { return static_cast<double>(us) * 1e-6; }

inline int Index(EkfSource s) { return static_cast<int>(s); }

// The chi-square quantile for 1, 2 or 3 degrees of freedom: the gates (robot_ekf_models.cpp).
double ChiSquareQuantile(double p, int dof);

// What one update does: its model, noise and gate, filled in before MRPT runs it.
enum class Model { kNone, kGnssPosition, kGnssVelocity, kRelative, kSpeed, kHeading, kPose };

struct Update {
  Model model = Model::kNone;
  int dim = 0;
  Eigen::Vector3d z = Eigen::Vector3d::Zero();
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  double gate = 0.0;  // <= 0: not gated.
  double antenna_x_m = 0.0, antenna_y_m = 0.0, interval_s = 0.0;
  // Relative poses: the covariance the source reported, when r is scaled from it.
  bool scaled = false;
  Eigen::Matrix3d r_reported = Eigen::Matrix3d::Identity();
  // Out:
  double nis = 0.0;
  double nis_reported = std::numeric_limits<double>::quiet_NaN();  // with r_reported; NaN: none
  // The innovation whitened by the reported innovation covariance (L^-1 nu, S = L L^T): mean 0,
  // unit covariance for a source that is right about itself.
  Eigen::Vector3d white_reported = Eigen::Vector3d::Zero();
  bool gated = false;
  Eigen::Vector3d innovation = Eigen::Vector3d::Zero();
};

// The filter of MRPT, one observation of up to 3 components per iteration (smaller ones are
// padded with zero rows of H and unit noise, which leaves the update exact). An iteration either
// predicts (no observation) or updates (prediction skipped). The robot is MRPT's "vehicle" (6);
// the GNSS bias is its one "feature" (2), which MRPT keeps static in the prediction: its
// Gauss-Markov decay is applied by the caller (DecayBias), exactly, since it is linear and
// independent of the rest of the motion. Defined in robot_ekf_mrpt_filter.cpp.
class MrptFilter : public mrpt::bayes::CKalmanFilterCapable<6, 3, 2, 2> {
 public:
  MrptFilter();

  void Load(const Vector8& x, const Matrix8& p);
  void Store(Vector8& x, Matrix8& p) const;

  // with_gyro false: the constant-turn-rate model (no IMU); gyro_radps and gyro_var unused.
  void Predict(double dt_s, bool with_gyro, double gyro_radps, const Matrix6& q_extra,
               double gyro_var);
  void Correct(Update& u);

 protected:
  void OnGetAction(KFArray_ACT& u) const override;
  void OnTransitionModel(const KFArray_ACT& u, KFArray_VEH& x, bool& skip) const override;
  void OnTransitionJacobian(KFMatrix_VxV& f) const override;
  void OnTransitionNoise(KFMatrix_VxV& q) const override;
  void OnGetObservationNoise(KFMatrix_OxO& r) const override;
  void OnGetObservationsAndDataAssociation(vector_KFArray_OBS& out_z, std::vector<int>& da,
                                           const vector_KFArray_OBS& predictions, const KFMatrix& s,
                                           const std::vector<size_t>&,
                                           const KFMatrix_OxO&) override;
  void OnObservationModel(const std::vector<size_t>&, vector_KFArray_OBS& out) const override;
  void OnObservationJacobians(size_t, KFMatrix_OxV& hx, KFMatrix_OxF& hy) const override;
  void OnNormalizeStateVector() override;

 private:
  Vector6 Current() const;

  bool predict_ = false;
  bool with_gyro_ = true;
  double dt_s_ = 0.0;
  double gyro_ = 0.0;
  double gyro_var_ = 0.0;
  Matrix6 q_extra_ = Matrix6::Zero();
  Update* update_ = nullptr;
};

// The integrity check's last good fixes: each one's offset from the antenna at the estimated
// pose and its variance (RobotEkf::Impl::IntegrityAlarm). A ring: the newest overwrite the
// oldest; 64 hold 12 s at 5 Hz.
struct IntegrityWindow {
  struct Fix {
    int64_t t_us = 0;
    Eigen::Vector2d offset_m = Eigen::Vector2d::Zero();
    double var_m2 = 0.0;
  };
  static constexpr int kSize = 64;
  std::array<Fix, kSize> fixes{};
  int head = 0;   // where the next one goes
  int count = 0;  // held, <= kSize
  void Push(const Fix& f) {
    fixes[static_cast<std::size_t>(head)] = f;
    head = (head + 1) % kSize;
    count = std::min(count + 1, kSize);
  }
  const Fix& At(int i) const {  // 0 = the oldest held
    return fixes[static_cast<std::size_t>((head - count + i + kSize) % kSize)];
  }
};
// A window's mean needs this many fixes over this fraction of integrity_window_s.
constexpr int kIntegrityMinFixes = 10;
constexpr double kIntegrityMinSpan = 0.8;
// The mean of a window's fixes since from_us (offset from the estimate, variance), how many and
// the first one's time.
struct IntegrityMean {
  Eigen::Vector2d offset_m = Eigen::Vector2d::Zero();
  double var_m2 = 0.0;
  int n = 0;
  int64_t first_us = 0;
};
// The mean over the window_s before now_us; nullopt with fewer than kIntegrityMinFixes fixes
// or spanning less than kIntegrityMinSpan of it.
std::optional<IntegrityMean> WindowMean(const IntegrityWindow& w, int64_t now_us, double window_s);

// Everything that re-propagation must restore: the filter and the logic around it.
struct FilterState {
  int64_t t_us = 0;
  Vector8 x = Vector8::Zero();
  Matrix8 p = Matrix8::Identity();
  double gyro_radps = 0.0;
  bool has_gyro = false;
  int64_t gyro_t_us = 0;  // Sample time of gyro_radps.
  bool position_initialised = false;
  bool heading_initialised = false;
  // Heading initialisation baseline.
  bool baseline_started = false;
  Eigen::Vector2d baseline_start_m = Eigen::Vector2d::Zero();
  int64_t baseline_start_t_us = 0;
  // GNSS jump tracking.
  int jump_count = 0;
  int64_t jump_first_t_us = 0;
  // Map matching: its jump tracking, and when a match was last accepted (-1: never).
  int map_jump_count = 0;
  int64_t map_jump_first_t_us = 0;
  int64_t map_accepted_t_us = -1;
  // The integrity check: its window of fixes, its last alarm (-1: none), what that found, and
  // how many there were.
  IntegrityWindow integrity;
  int64_t integrity_alarm_t_us = -1;
  double integrity_offset_m = 0.0;
  double integrity_window_s = 0.0;
  int integrity_fixes = 0;
  int64_t integrity_alarms = 0;
  bool lock_confirmed = false;           // the GNSS agreed with the map lock over a window
  int64_t integrity_gnss_distrusted = 0;  // windows where a confirmed lock outvoted the GNSS
  int64_t map_jumps_refused = 0;          // persistent map jumps the GNSS contradicted
  // Per relative source (lidar, visual odometry): the NIS of its last samples and their
  // whitened innovations, with the covariance each reported (robot_ekf_relative.cpp).
  struct NisWindow {
    std::array<double, kMaxRelativeNisWindow> nis{};
    std::array<Eigen::Vector3d, kMaxRelativeNisWindow> white{};
    int count = 0, next = 0;
    double Mean() const;
    // n |mean whitened innovation|^2: chi-square with 3 degrees of freedom for a source that is
    // right about itself, whatever its scatter; n times the NIS for one that is off the same way
    // sample after sample (a bias the mean NIS alone calls a mere 4x overconfidence).
    double BiasStatistic() const;
    void Push(double v, const Eigen::Vector3d& w, int window);
  };
  std::array<NisWindow, 2> relative_nis;
};

enum class Outcome : uint8_t {
  kNone,
  kAccepted,
  kGated,
  kRejectedQuality,
  kJumpReaccepted,
};

struct Result {
  EkfSource source = EkfSource::kImu;
  Outcome outcome = Outcome::kNone;
};

struct RelativeInput {
  RelativePoseSample sample;
  EkfSource source = EkfSource::kRelativePose;
};

using Payload =
    std::variant<ImuSample, GnssSample, RelativeInput, SpeedSample, MapPoseSample, PosePriorSample>;

struct Event {
  int64_t t_us = 0;
  uint64_t seq = 0;
  Payload payload;
  FilterState post;
  std::array<Result, 2> results{};
};

}  // namespace ekf_internal

// The filter with its history. Where each part is defined:
//   robot_ekf_history.cpp   construction, prediction, Correct, Apply, the history and replay;
//   robot_ekf_gnss.cpp      GNSS position and velocity, the GNSS bias, heading initialisation;
//   robot_ekf_relative.cpp  relative poses and their covariance matching;
//   robot_ekf_map_mag.cpp   map-matched poses and the magnetometer heading;
//   robot_ekf_health.cpp    the per-source counters (Count, Tally).
struct RobotEkf::Impl {
  using FilterState = ekf_internal::FilterState;
  using Update = ekf_internal::Update;
  using Outcome = ekf_internal::Outcome;
  using Result = ekf_internal::Result;
  using Event = ekf_internal::Event;
  using Payload = ekf_internal::Payload;

  explicit Impl(const Options& o);

  Options options;
  GeographicLib::LocalCartesian enu;
  std::array<double, 4> gate{};
  ekf_internal::MrptFilter filter;

  bool started = false;
  FilterState base;  // State before the first event in the history.
  std::deque<Event> events;
  uint64_t next_seq = 0;
  bool have_imu = false;
  bool have_clock = false;  // AdvanceTo() was called.
  int64_t now_us = 0;
  int64_t last_imu_t_us = 0;
  int64_t repropagations = 0;
  int64_t internal_errors = 0;
  std::array<EkfSourceHealth, kEkfSourceCount> health{};

  const FilterState& Newest() const { return events.empty() ? base : events.back().post; }

  FilterState InitialState(int64_t t_us) const;

  // --- Prediction ------------------------------------------------------------------------
  bool Run(FilterState& s, const std::function<void()>& step);
  void PredictTo(FilterState& s, int64_t t_us);
  void DecayBias(FilterState& s, double dt_s) const;

  // --- Updates ---------------------------------------------------------------------------
  Outcome Correct(FilterState& s, Update& u, EkfSource source);
  bool GnssQualityOk(const GnssSample& g) const;
  void ApplyGnss(FilterState& s, const GnssSample& g, std::array<Result, 2>& results);
  Eigen::Vector2d AntennaOffset(const FilterState& s) const;
  bool IntegrityAlarm(FilterState& s, const GnssSample& g, const Eigen::Vector2d& z,
                      double fix_var, bool map_in_use) const;
  void TryInitHeading(FilterState& s, const GnssSample& g, const Eigen::Vector2d& z, double sd);
  Outcome ApplyMag(FilterState& s, const ImuSample& m);
  Outcome ApplyMapPose(FilterState& s, const MapPoseSample& m);
  bool GnssContradictsJump(const FilterState& s, const Eigen::Vector2d& jump_m,
                           int64_t t_us) const;
  Outcome ApplyPosePrior(FilterState& s, const PosePriorSample& m) const;
  // A relative pose, its covariance scaled by the source's recent consistency.
  Outcome ApplyRelative(FilterState& s, const ekf_internal::RelativeInput& rel);
  void Apply(FilterState& s, Event& ev);

  // --- Counters and history ----------------------------------------------------------------
  static void Count(EkfSourceCounters& c, Outcome o, int sign);
  void Tally(const Event& ev, int sign);
  void Replay(size_t i);
  void Prune();
  bool Add(int64_t t_us, Payload payload, EkfSource source, bool is_imu);

  EkfEstimate ToEstimate(const FilterState& s) const;
};

}  // namespace autopilot::estimation
