#include "autopilot/estimation/robot_ekf.hpp"

#include <mrpt/bayes/CKalmanFilterCapable.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <deque>
#include <exception>
#include <functional>
#include <limits>
#include <numbers>
#include <utility>
#include <variant>

namespace autopilot::estimation {
namespace {

using Vector6 = RobotEkf::Vector6;
using Matrix6 = RobotEkf::Matrix6;

constexpr double kPi = std::numbers::pi;
constexpr int kX = 0, kY = 1, kYaw = 2, kV = 3, kR = 4, kB = 5;
constexpr int kMaxRelativeNisWindow = 32;  // Options::relative_nis_window at most
// The filter's own state appends the GNSS receiver's bias (east, north, m) to the public six.
constexpr int kGe = 6, kGn = 7, kN = 8;
using Vector8 = Eigen::Matrix<double, kN, 1>;
using Matrix8 = Eigen::Matrix<double, kN, kN>;

double Wrap(double a) {
  if (!std::isfinite(a)) return a;
  a = std::remainder(a, 2.0 * kPi);
  if (a <= -kPi) a += 2.0 * kPi;
  return a;
}

size_t Z(int i) { return static_cast<size_t>(i); }

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

double ToSeconds(int64_t us) { return static_cast<double>(us) * 1e-6; }

// Chi-square CDF for 1, 2 and 3 degrees of freedom (closed forms).
double ChiSquareCdf(double x, int dof) {
  if (x <= 0.0) return 0.0;
  switch (dof) {
    case 1:
      return std::erf(std::sqrt(x / 2.0));
    case 2:
      return 1.0 - std::exp(-x / 2.0);
    default:
      return std::erf(std::sqrt(x / 2.0)) - std::sqrt(2.0 * x / kPi) * std::exp(-x / 2.0);
  }
}

// Inverse of ChiSquareCdf by bisection.
double ChiSquareQuantile(double p, int dof) {
  double lo = 0.0, hi = 1000.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (ChiSquareCdf(mid, dof) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// sin(a)/a and (1 - cos(a))/a with their derivatives, stable near a = 0.
void ArcTerms(double a, double& s, double& c, double& ds, double& dc) {
  if (std::abs(a) < 1e-4) {
    const double a2 = a * a;
    s = 1.0 - a2 / 6.0;
    c = a / 2.0 - a * a2 / 24.0;
    ds = -a / 3.0;
    dc = 0.5 - a2 / 8.0;
    return;
  }
  s = std::sin(a) / a;
  c = (1.0 - std::cos(a)) / a;
  ds = (std::cos(a) * a - std::sin(a)) / (a * a);
  dc = (std::sin(a) * a - (1.0 - std::cos(a))) / (a * a);
}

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
// independent of the rest of the motion.
class MrptFilter : public mrpt::bayes::CKalmanFilterCapable<6, 3, 2, 2> {
 public:
  MrptFilter() {
    KF_options.method = mrpt::bayes::kfEKFNaive;
    KF_options.use_analytic_transition_jacobian = true;
    KF_options.use_analytic_observation_jacobian = true;
    m_xkk.resize(kN);
    m_pkk.setSize(kN, kN);
    setMinLoggingLevel(mrpt::system::LVL_ERROR);
  }

  void Load(const Vector8& x, const Matrix8& p) {
    for (int i = 0; i < kN; ++i) {
      m_xkk[Z(i)] = x(i);
      for (int j = 0; j < kN; ++j) m_pkk(Z(i), Z(j)) = p(i, j);
    }
  }
  void Store(Vector8& x, Matrix8& p) const {
    for (int i = 0; i < kN; ++i) {
      x(i) = m_xkk[Z(i)];
      for (int j = 0; j < kN; ++j) p(i, j) = m_pkk(Z(i), Z(j));
    }
    p = 0.5 * (p + p.transpose()).eval();
  }

  // with_gyro false: the constant-turn-rate model (no IMU); gyro_radps and gyro_var unused.
  void Predict(double dt_s, bool with_gyro, double gyro_radps, const Matrix6& q_extra,
               double gyro_var) {
    predict_ = true;
    with_gyro_ = with_gyro;
    dt_s_ = dt_s;
    gyro_ = gyro_radps;
    q_extra_ = q_extra;
    gyro_var_ = gyro_var;
    update_ = nullptr;
    runOneKalmanIteration();
  }
  void Correct(Update& u) {
    predict_ = false;
    update_ = &u;
    runOneKalmanIteration();
    update_ = nullptr;
  }

 protected:
  void OnGetAction(KFArray_ACT& u) const override {
    u[0] = dt_s_;
    u[1] = gyro_;
  }
  void OnTransitionModel(const KFArray_ACT& u, KFArray_VEH& x, bool& skip) const override {
    if (!predict_) {
      skip = true;
      return;
    }
    Vector6 s;
    for (int i = 0; i < 6; ++i) s(i) = x[i];
    const Vector6 n =
        with_gyro_ ? RobotEkf::Motion(s, u[1], u[0]) : RobotEkf::MotionWithoutGyro(s, u[0]);
    for (int i = 0; i < 6; ++i) x[i] = n(i);
  }
  void OnTransitionJacobian(KFMatrix_VxV& f) const override {
    const Matrix6 j = with_gyro_ ? RobotEkf::MotionJacobian(Current(), gyro_, dt_s_)
                                 : RobotEkf::MotionWithoutGyroJacobian(Current(), dt_s_);
    for (int r = 0; r < 6; ++r) {
      for (int c = 0; c < 6; ++c) f(r, c) = j(r, c);
    }
  }
  void OnTransitionNoise(KFMatrix_VxV& q) const override {
    // Gyro noise enters through d f / d g; the rest is additive random walk.
    const Vector6 s = Current();
    const double w = gyro_ - s(kB);
    const double th = s(kYaw) + 0.5 * w * dt_s_;
    Vector6 g;
    g << -s(kV) * dt_s_ * std::sin(th) * 0.5 * dt_s_, s(kV) * dt_s_ * std::cos(th) * 0.5 * dt_s_,
        dt_s_, 0.0, 1.0, 0.0;
    const Matrix6 qq = with_gyro_ ? Matrix6(g * g.transpose() * gyro_var_ + q_extra_) : q_extra_;
    for (int r = 0; r < 6; ++r) {
      for (int c = 0; c < 6; ++c) q(r, c) = qq(r, c);
    }
  }
  void OnGetObservationNoise(KFMatrix_OxO& r) const override {
    r.setIdentity();
    if (update_ == nullptr) return;
    for (int i = 0; i < update_->dim; ++i) {
      for (int j = 0; j < update_->dim; ++j) r(i, j) = update_->r(i, j);
    }
  }
  void OnGetObservationsAndDataAssociation(vector_KFArray_OBS& out_z, std::vector<int>& da,
                                           const vector_KFArray_OBS& predictions, const KFMatrix& s,
                                           const std::vector<size_t>&,
                                           const KFMatrix_OxO&) override {
    out_z.clear();
    da.clear();
    if (update_ == nullptr || predictions.size() != 1) return;
    Update& u = *update_;
    const int n = u.dim;
    Eigen::Vector3d nu = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) nu(i) = u.z(i) - predictions[0][i];
    if (u.model == Model::kHeading) nu(0) = Wrap(nu(0));
    if (u.model == Model::kRelative || u.model == Model::kPose) nu(2) = Wrap(nu(2));
    Eigen::MatrixXd sn(n, n);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) sn(i, j) = s(Z(i), Z(j));
    }
    const Eigen::LLT<Eigen::MatrixXd> llt(sn);
    if (llt.info() != Eigen::Success) {
      u.gated = true;
      u.nis = std::numeric_limits<double>::infinity();
      return;
    }
    const Eigen::VectorXd nun = nu.head(n);
    u.nis = nun.dot(llt.solve(nun));
    if (u.model == Model::kRelative) {
      Eigen::MatrixXd reported = sn;
      if (u.scaled) reported += (u.r_reported - u.r).topLeftCorner(n, n);
      const Eigen::LLT<Eigen::MatrixXd> llt_reported(reported);
      if (llt_reported.info() == Eigen::Success) {
        const Eigen::VectorXd white = llt_reported.matrixL().solve(nun);
        u.white_reported.head(n) = white;
        u.nis_reported = white.squaredNorm();
      } else {
        u.nis_reported = std::numeric_limits<double>::infinity();
      }
    }
    u.innovation = nu;
    u.gated = u.gate > 0.0 && !(u.nis <= u.gate);
    if (u.gated) return;
    KFArray_OBS z;
    // z = prediction + wrapped innovation, so the default subtraction gives the wrapped value.
    for (int i = 0; i < 3; ++i) z[i] = predictions[0][i] + nu(i);
    out_z.push_back(z);
    da.push_back(0);  // The one feature: the GNSS bias (its Jacobian is zero but for GNSS fixes).
  }
  void OnObservationModel(const std::vector<size_t>&, vector_KFArray_OBS& out) const override {
    out.resize(1);
    KFArray_OBS h;
    h.setZero();
    if (update_ != nullptr) {
      const Vector6 s = Current();
      const Update& u = *update_;
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      switch (u.model) {
        case Model::kGnssPosition:
          // The receiver reports the antenna's position plus its bias.
          v.head<2>() = RobotEkf::GnssPositionModel(s, u.antenna_x_m, u.antenna_y_m) +
                        Eigen::Vector2d(m_xkk[Z(kGe)], m_xkk[Z(kGn)]);
          break;
        case Model::kGnssVelocity:
          v.head<2>() = RobotEkf::VelocityModel(s);
          break;
        case Model::kRelative:
          v = RobotEkf::RelativeModel(s, u.interval_s);
          break;
        case Model::kSpeed:
          v(0) = s(kV);
          break;
        case Model::kHeading:
          v(0) = s(kYaw);
          break;
        case Model::kPose:
          v << s(kX), s(kY), s(kYaw);
          break;
        case Model::kNone:
          break;
      }
      for (int i = 0; i < 3; ++i) h[i] = v(i);
    }
    out[0] = h;
  }
  void OnObservationJacobians(size_t, KFMatrix_OxV& hx, KFMatrix_OxF& hy) const override {
    hx.setZero();
    hy.setZero();
    if (update_ == nullptr) return;
    const Vector6 s = Current();
    const Update& u = *update_;
    Eigen::Matrix<double, 3, 6> j = Eigen::Matrix<double, 3, 6>::Zero();
    switch (u.model) {
      case Model::kGnssPosition:
        j.topRows<2>() = RobotEkf::GnssPositionJacobian(s, u.antenna_x_m, u.antenna_y_m);
        break;
      case Model::kGnssVelocity:
        j.topRows<2>() = RobotEkf::VelocityJacobian(s);
        break;
      case Model::kRelative:
        j = RobotEkf::RelativeJacobian(s, u.interval_s);
        break;
      case Model::kSpeed:
        j(0, kV) = 1.0;
        break;
      case Model::kHeading:
        j(0, kYaw) = 1.0;
        break;
      case Model::kPose:
        j(0, kX) = j(1, kY) = j(2, kYaw) = 1.0;
        break;
      case Model::kNone:
        break;
    }
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 6; ++c) hx(r, c) = j(r, c);
    }
    if (u.model == Model::kGnssPosition) hy(0, 0) = hy(1, 1) = 1.0;
  }
  void OnNormalizeStateVector() override { m_xkk[kYaw] = Wrap(m_xkk[kYaw]); }

 private:
  Vector6 Current() const {
    Vector6 s;
    for (int i = 0; i < 6; ++i) s(i) = m_xkk[Z(i)];
    return s;
  }

  bool predict_ = false;
  bool with_gyro_ = true;
  double dt_s_ = 0.0;
  double gyro_ = 0.0;
  double gyro_var_ = 0.0;
  Matrix6 q_extra_ = Matrix6::Zero();
  Update* update_ = nullptr;
};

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
  // Per relative source (lidar, visual odometry): the NIS of its last samples and their
  // whitened innovations, with the covariance each reported.
  struct NisWindow {
    std::array<double, kMaxRelativeNisWindow> nis{};
    std::array<Eigen::Vector3d, kMaxRelativeNisWindow> white{};
    int count = 0, next = 0;
    double Mean() const {
      double sum = 0.0;
      for (int i = 0; i < count; ++i) sum += nis[static_cast<std::size_t>(i)];
      return count > 0 ? sum / count : 0.0;
    }
    // n |mean whitened innovation|^2: chi-square with 3 degrees of freedom for a source that is
    // right about itself, whatever its scatter; n times the NIS for one that is off the same way
    // sample after sample (a bias the mean NIS alone calls a mere 4x overconfidence).
    double BiasStatistic() const {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int i = 0; i < count; ++i) sum += white[static_cast<std::size_t>(i)];
      return count > 0 ? sum.squaredNorm() / count : 0.0;
    }
    void Push(double v, const Eigen::Vector3d& w, int window) {
      nis[static_cast<std::size_t>(next)] = v;
      white[static_cast<std::size_t>(next)] = w;
      next = (next + 1) % window;
      count = std::min(count + 1, window);
    }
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

using Payload = std::variant<ImuSample, GnssSample, RelativeInput, SpeedSample, MapPoseSample>;

struct Event {
  int64_t t_us = 0;
  uint64_t seq = 0;
  Payload payload;
  FilterState post;
  std::array<Result, 2> results{};
};

int Index(EkfSource s) { return static_cast<int>(s); }

}  // namespace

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
  }
  return "unknown";
}

// ---------------------------------------------------------------------------------------------
// Models.

Vector6 RobotEkf::Motion(const Vector6& s, double gyro_z_radps, double dt_s) {
  const double w = gyro_z_radps - s(kB);
  const double th = s(kYaw) + 0.5 * w * dt_s;
  Vector6 n = s;
  n(kX) += s(kV) * dt_s * std::cos(th);
  n(kY) += s(kV) * dt_s * std::sin(th);
  n(kYaw) = Wrap(s(kYaw) + w * dt_s);
  n(kR) = w;
  return n;
}

Vector6 RobotEkf::MotionWithoutGyro(const Vector6& s, double dt_s) {
  const double w = s(kR);
  const double th = s(kYaw) + 0.5 * w * dt_s;
  Vector6 n = s;
  n(kX) += s(kV) * dt_s * std::cos(th);
  n(kY) += s(kV) * dt_s * std::sin(th);
  n(kYaw) = Wrap(s(kYaw) + w * dt_s);
  return n;
}

Matrix6 RobotEkf::MotionWithoutGyroJacobian(const Vector6& s, double dt_s) {
  const double w = s(kR);
  const double th = s(kYaw) + 0.5 * w * dt_s;
  const double c = std::cos(th), sn = std::sin(th);
  Matrix6 f = Matrix6::Identity();
  f(kX, kYaw) = -s(kV) * dt_s * sn;
  f(kX, kV) = dt_s * c;
  f(kX, kR) = -s(kV) * dt_s * sn * 0.5 * dt_s;
  f(kY, kYaw) = s(kV) * dt_s * c;
  f(kY, kV) = dt_s * sn;
  f(kY, kR) = s(kV) * dt_s * c * 0.5 * dt_s;
  f(kYaw, kR) = dt_s;
  return f;
}

Matrix6 RobotEkf::MotionJacobian(const Vector6& s, double gyro_z_radps, double dt_s) {
  const double w = gyro_z_radps - s(kB);
  const double th = s(kYaw) + 0.5 * w * dt_s;
  const double c = std::cos(th), sn = std::sin(th);
  Matrix6 f = Matrix6::Identity();
  f(kX, kYaw) = -s(kV) * dt_s * sn;
  f(kX, kV) = dt_s * c;
  f(kX, kB) = s(kV) * dt_s * sn * 0.5 * dt_s;
  f(kY, kYaw) = s(kV) * dt_s * c;
  f(kY, kV) = dt_s * sn;
  f(kY, kB) = -s(kV) * dt_s * c * 0.5 * dt_s;
  f(kYaw, kB) = -dt_s;
  f(kR, kR) = 0.0;
  f(kR, kB) = -1.0;
  return f;
}

Eigen::Vector3d RobotEkf::RelativeModel(const Vector6& s, double T_s) {
  // Constant speed v and yaw rate r over T: an arc, Eq. of the unicycle integrated exactly.
  const double a = s(kR) * T_s;
  double sa, ca, dsa, dca;
  ArcTerms(a, sa, ca, dsa, dca);
  return {s(kV) * T_s * sa, s(kV) * T_s * ca, a};
}

Eigen::Matrix<double, 3, 6> RobotEkf::RelativeJacobian(const Vector6& s, double T_s) {
  const double a = s(kR) * T_s;
  double sa, ca, dsa, dca;
  ArcTerms(a, sa, ca, dsa, dca);
  Eigen::Matrix<double, 3, 6> j = Eigen::Matrix<double, 3, 6>::Zero();
  j(0, kV) = T_s * sa;
  j(0, kR) = s(kV) * T_s * dsa * T_s;
  j(1, kV) = T_s * ca;
  j(1, kR) = s(kV) * T_s * dca * T_s;
  j(2, kR) = T_s;
  return j;
}

Eigen::Vector2d RobotEkf::GnssPositionModel(const Vector6& s, double ax, double ay) {
  const double c = std::cos(s(kYaw)), sn = std::sin(s(kYaw));
  return {s(kX) + c * ax - sn * ay, s(kY) + sn * ax + c * ay};
}

Eigen::Matrix<double, 2, 6> RobotEkf::GnssPositionJacobian(const Vector6& s, double ax, double ay) {
  const double c = std::cos(s(kYaw)), sn = std::sin(s(kYaw));
  Eigen::Matrix<double, 2, 6> j = Eigen::Matrix<double, 2, 6>::Zero();
  j(0, kX) = 1.0;
  j(1, kY) = 1.0;
  j(0, kYaw) = -sn * ax - c * ay;
  j(1, kYaw) = c * ax - sn * ay;
  return j;
}

Eigen::Vector2d RobotEkf::VelocityModel(const Vector6& s) {
  return {s(kV) * std::cos(s(kYaw)), s(kV) * std::sin(s(kYaw))};
}

Eigen::Matrix<double, 2, 6> RobotEkf::VelocityJacobian(const Vector6& s) {
  Eigen::Matrix<double, 2, 6> j = Eigen::Matrix<double, 2, 6>::Zero();
  const double c = std::cos(s(kYaw)), sn = std::sin(s(kYaw));
  j(0, kYaw) = -s(kV) * sn;
  j(0, kV) = c;
  j(1, kYaw) = s(kV) * c;
  j(1, kV) = sn;
  return j;
}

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
// The filter with its history.

struct RobotEkf::Impl {
  explicit Impl(const Options& o)
      : options(o), enu(o.origin_lat_deg, o.origin_lon_deg, o.origin_alt_m) {
    for (int d = 1; d <= 3; ++d) gate[Z(d)] = ChiSquareQuantile(o.gate_probability, d);
    for (int i = 0; i < kEkfSourceCount; ++i) health[Z(i)].source = static_cast<EkfSource>(i);
  }

  Options options;
  GeographicLib::LocalCartesian enu;
  std::array<double, 4> gate{};
  MrptFilter filter;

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

  FilterState InitialState(int64_t t_us) const {
    FilterState s;
    s.t_us = t_us;
    Vector8 d;
    d << options.uninitialised_position_stddev_m, options.uninitialised_position_stddev_m,
        options.uninitialised_heading_stddev_rad, options.initial_speed_stddev_mps,
        options.gyro_stddev_radps, options.initial_gyro_bias_stddev_radps,
        options.gnss_bias_stddev_m, options.gnss_bias_stddev_m;
    s.p = d.cwiseAbs2().asDiagonal();
    return s;
  }

  // --- Prediction ------------------------------------------------------------------------
  bool Run(FilterState& s, const std::function<void()>& step) {
    try {
      filter.Load(s.x, s.p);
      step();
      Vector8 x;
      Matrix8 p;
      filter.Store(x, p);
      if (!x.allFinite() || !p.allFinite()) {
        ++internal_errors;
        return false;
      }
      s.x = x;
      s.p = p;
      return true;
    } catch (const std::exception&) {
      ++internal_errors;
      return false;
    }
  }

  void PredictTo(FilterState& s, int64_t t_us) {
    // A long gap (no input for minutes, or a query far ahead) is bridged in at most
    // kMaxPredictSteps steps, so that the cost stays bounded.
    constexpr int64_t kMaxPredictSteps = 1000;
    const int64_t max_step_us =
        std::max<int64_t>({1, static_cast<int64_t>(std::llround(options.max_predict_step_s * 1e6)),
                           (t_us - s.t_us) / kMaxPredictSteps});
    const int64_t imu_timeout_us = static_cast<int64_t>(std::llround(options.imu_timeout_s * 1e6));
    while (s.t_us < t_us) {
      const int64_t step_us = std::min(max_step_us, t_us - s.t_us);
      const double dt = ToSeconds(step_us);
      Matrix6 q = Matrix6::Zero();
      const double pw = options.position_walk_m_per_sqrt_s;
      q(kX, kX) = q(kY, kY) = pw * pw * dt;
      q(kV, kV) = options.accel_noise_mps2 * options.accel_noise_mps2 * dt;
      q(kB, kB) =
          options.gyro_bias_walk_radps_per_sqrt_s * options.gyro_bias_walk_radps_per_sqrt_s * dt;
      // Gyro white noise as a density: yaw variance grows as sigma^2 * T_imu * dt.
      const double gyro_var =
          options.gyro_stddev_radps * options.gyro_stddev_radps * options.imu_period_s / dt;
      const double gyro = s.gyro_radps;
      // Without a recent gyro sample the yaw rate is a state of its own (constant turn rate).
      const bool with_gyro = s.has_gyro && s.t_us - s.gyro_t_us <= imu_timeout_us;
      if (!with_gyro) {
        q(kR, kR) = options.yaw_accel_noise_radps2 * options.yaw_accel_noise_radps2 * dt;
      }
      Run(s, [&] { filter.Predict(dt, with_gyro, gyro, q, gyro_var); });
      DecayBias(s, dt);
      s.t_us += step_us;
    }
  }

  // The GNSS bias over dt: first-order Gauss-Markov, b' = phi b with noise keeping it stationary
  // at gnss_bias_stddev_m (state transition diag(I6, phi I2) applied to the covariance too).
  void DecayBias(FilterState& s, double dt_s) const {
    const double phi = std::exp(-dt_s / options.gnss_bias_time_constant_s);
    s.x.segment<2>(kGe) *= phi;
    s.p.block<6, 2>(0, kGe) *= phi;
    s.p.block<2, 6>(kGe, 0) *= phi;
    s.p.block<2, 2>(kGe, kGe) *= phi * phi;
    const double q = options.gnss_bias_stddev_m * options.gnss_bias_stddev_m * (1.0 - phi * phi);
    s.p(kGe, kGe) += q;
    s.p(kGn, kGn) += q;
  }

  // --- Updates ---------------------------------------------------------------------------
  Outcome Correct(FilterState& s, Update& u, EkfSource source) {
    EkfSourceHealth& h = health[static_cast<size_t>(Index(source))];
    Run(s, [&] { filter.Correct(u); });
    h.last_nis = u.nis;
    h.last_nis_ratio = u.gate > 0.0 ? u.nis / u.gate : 0.0;
    return u.gated ? Outcome::kGated : Outcome::kAccepted;
  }

  bool GnssQualityOk(const GnssSample& g) const {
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

  void ApplyGnss(FilterState& s, const GnssSample& g, std::array<Result, 2>& results) {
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
    const double floor_var =
        options.gnss_min_position_stddev_m * options.gnss_min_position_stddev_m;
    // One fix's own error over the bias; fused one after another, at least the residual floor
    // (its time-correlated part, see the header).
    const double fix_var = std::max(floor_var, sd * sd - bias_var);
    const double var =
        std::max(fix_var, options.gnss_residual_stddev_m * options.gnss_residual_stddev_m);
    const Eigen::Matrix2d r_pos = var * Eigen::Matrix2d::Identity();

    if (!s.position_initialised) {
      // Position = fix - bias, the bias at its prior (zero, gnss_bias_stddev_m): the two are
      // correlated from the start, so a later map match corrects the bias as well.
      const double c = std::cos(s.x(kYaw)), sn = std::sin(s.x(kYaw));
      s.x(kX) = e - (c * options.gnss_antenna_x_m - sn * options.gnss_antenna_y_m) - s.x(kGe);
      s.x(kY) = n - (sn * options.gnss_antenna_x_m + c * options.gnss_antenna_y_m) - s.x(kGn);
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

  void TryInitHeading(FilterState& s, const GnssSample& g, const Eigen::Vector2d& z, double sd) {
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
      const double course_yaw = Wrap(kPi / 2 - g.course_rad);
      // A turn during the baseline makes bearing and course disagree: start again.
      if (std::abs(Wrap(course_yaw - bearing)) > 0.5) {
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
    s.x(kYaw) = Wrap(yaw);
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

  Outcome ApplyMag(FilterState& s, const ImuSample& m) {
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
        Wrap(kPi / 2 - options.mag_declination_rad - std::atan2(m.mag_y_ut, m.mag_x_ut));
    // Heading without a trusted magnetometer comes from GNSS; the magnetometer only refines it.
    // A calibrated one (mag_initialises_heading) sets it at rest from a reading that passed the
    // field norm and inclination checks.
    if (!s.heading_initialised) {
      if (!options.mag_initialises_heading) return Outcome::kNone;
      s.x(kYaw) = yaw;
      s.p.row(kYaw).setZero();
      s.p.col(kYaw).setZero();
      s.p(kYaw, kYaw) = options.mag_heading_stddev_rad * options.mag_heading_stddev_rad;
      s.heading_initialised = true;
      return Outcome::kAccepted;
    }
    if (std::abs(Wrap(yaw - s.x(kYaw))) > options.mag_max_disagreement_rad) {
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
  Outcome ApplyMapPose(FilterState& s, const MapPoseSample& m) {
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
      if (s.map_jump_count >= options.map_jump_persist_matches &&
          ToSeconds(m.t_us - s.map_jump_first_t_us) >= options.map_jump_persist_s) {
        s = before;
        const Eigen::Vector3d nu = u.innovation;
        s.p.block<3, 3>(kX, kX) += nu * nu.transpose();
        Update u2 = u;
        u2.r *= options.map_jump_noise_factor;
        u2.gate = 0.0;
        Correct(s, u2, EkfSource::kMapMatch);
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

  // Applies one event to `s` (which ends at the event's time).
  void Apply(FilterState& s, Event& ev) {
    PredictTo(s, ev.t_us);
    ev.results = {};
    if (const auto* imu = std::get_if<ImuSample>(&ev.payload)) {
      s.gyro_radps = imu->gyro_z_radps;
      s.has_gyro = true;
      s.gyro_t_us = imu->t_us;
      ev.results[0] = {EkfSource::kImu, Outcome::kAccepted};
      if (imu->has_mag) ev.results[1] = {EkfSource::kMagnetometer, ApplyMag(s, *imu)};
    } else if (const auto* g = std::get_if<GnssSample>(&ev.payload)) {
      ApplyGnss(s, *g, ev.results);
    } else if (const auto* rel = std::get_if<RelativeInput>(&ev.payload)) {
      const RelativePoseSample& r = rel->sample;
      Update u;
      u.model = Model::kRelative;
      u.dim = 3;
      u.z << r.dx_m, r.dy_m, r.dyaw_rad;
      u.interval_s = ToSeconds(r.t1_us - r.t0_us);
      u.gate = gate[3];
      u.r = r.covariance;
      // The covariance scaled by the source's recent consistency.
      const int window = options.relative_nis_window;
      FilterState::NisWindow& w = s.relative_nis[rel->source == EkfSource::kVisualOdometry ? 1 : 0];
      if (window > 0 && w.count == window) {
        // A persistent bias scales by the statistic itself (its mean innovation then sits
        // within a sigma of the window's): the statistic past its chi-square 99.9 % point
        // once divided by the scatter the mean NIS shows (the X4's honest ICP runs ~1.4x its
        // reported variance, which alone would pass the point one window in a hundred).
        constexpr double kBiasChi2 = 16.27;  // 3 degrees of freedom, 99.9 %
        const double mean = w.Mean();
        const double bias = w.BiasStatistic();
        const bool biased = bias > kBiasChi2 * std::max(1.0, mean / 3.0);
        const double scale = std::clamp(std::max(mean, biased ? bias : 0.0) / 3.0, 1.0,
                                        options.relative_max_noise_scale);
        if (scale > 1.0) {
          u.scaled = true;
          u.r_reported = r.covariance;
          u.r = scale * r.covariance;
        }
      }
      ev.results[0] = {rel->source, Correct(s, u, rel->source)};
      if (window > 0 && std::isfinite(u.nis_reported))
        w.Push(u.nis_reported, u.white_reported, window);
    } else if (const auto* mp = std::get_if<MapPoseSample>(&ev.payload)) {
      ev.results[0] = {EkfSource::kMapMatch, ApplyMapPose(s, *mp)};
    } else if (const auto* sp = std::get_if<SpeedSample>(&ev.payload)) {
      Update u;
      u.model = Model::kSpeed;
      u.dim = 1;
      u.z(0) = sp->speed_mps;
      u.r.setIdentity();
      u.r(0, 0) = sp->variance_m2ps2;
      u.gate = gate[1];
      ev.results[0] = {EkfSource::kSpeed, Correct(s, u, EkfSource::kSpeed)};
    }
  }

  static void Count(EkfSourceCounters& c, Outcome o, int sign) {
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

  void Tally(const Event& ev, int sign) {
    for (const Result& r : ev.results) {
      if (r.outcome == Outcome::kNone) continue;
      EkfSourceHealth& h = health[static_cast<size_t>(Index(r.source))];
      Count(h.counters, r.outcome, sign);
      if (sign > 0 && (r.outcome == Outcome::kAccepted || r.outcome == Outcome::kJumpReaccepted)) {
        h.last_accepted_t_us = std::max(h.last_accepted_t_us, ev.t_us);
      }
    }
  }

  // Re-applies events from index i to the end.
  void Replay(size_t i) {
    FilterState s = i == 0 ? base : events[i - 1].post;
    for (size_t k = i; k < events.size(); ++k) {
      Event& ev = events[k];
      Tally(ev, -1);  // A new event has no results yet: no-op.
      Apply(s, ev);
      Tally(ev, +1);
      ev.post = s;
      if (k != i) ++repropagations;
    }
  }

  void Prune() {
    const int64_t horizon_us = static_cast<int64_t>(std::llround(options.max_delay_s * 1e6));
    while (!events.empty() && (events.front().t_us < now_us - horizon_us ||
                               events.size() > static_cast<size_t>(options.max_history_inputs))) {
      base = events.front().post;
      events.pop_front();
    }
  }

  // Arrival of any input: the clock checks, the history and the re-propagation.
  bool Add(int64_t t_us, Payload payload, EkfSource source, bool is_imu) {
    EkfSourceHealth& h = health[static_cast<size_t>(Index(source))];
    ++h.counters.received;
    if (!started) {
      started = true;
      base = InitialState(t_us);
      now_us = t_us;
    }
    if (is_imu && !have_imu) {
      have_imu = true;
      now_us = std::max(now_us, t_us);
    }
    const bool reference = have_imu || have_clock;
    const int64_t horizon_us = static_cast<int64_t>(std::llround(options.max_delay_s * 1e6));
    const int64_t future_us = static_cast<int64_t>(std::llround(options.max_future_s * 1e6));
    // The shell's clock (AdvanceTo) and the IMU are the reference; another source ahead of
    // them by more than max_future_s has a wrong clock.
    if (!is_imu && reference && t_us > now_us + future_us) {
      ++h.counters.rejected_clock;
      return false;
    }
    if (!is_imu || have_clock) {
      const double lag_s = ToSeconds(now_us - t_us);
      h.lag_mean_s += options.lag_filter_gain * (lag_s - h.lag_mean_s);
      h.lagging = h.lag_mean_s > options.lag_warn_s;
    }
    if (t_us < now_us - horizon_us || t_us < base.t_us) {
      ++h.counters.too_old;
      return false;
    }
    if (is_imu || !reference) now_us = std::max(now_us, t_us);

    Event ev;
    ev.t_us = t_us;
    ev.seq = next_seq++;
    ev.payload = std::move(payload);
    // Insert after every event of the same or an earlier time: ties keep arrival order.
    auto it = std::upper_bound(events.begin(), events.end(), t_us,
                               [](int64_t t, const Event& e) { return t < e.t_us; });
    const bool late = it != events.end();
    if (late) ++h.counters.out_of_order;
    const size_t index = static_cast<size_t>(it - events.begin());
    events.insert(it, std::move(ev));
    Replay(index);
    const Event& done = events[index];
    const bool ok = done.results[0].outcome == Outcome::kAccepted ||
                    done.results[0].outcome == Outcome::kJumpReaccepted;
    Prune();
    return ok;
  }

  EkfEstimate ToEstimate(const FilterState& s) const {
    EkfEstimate e;
    e.valid = started;
    e.t_us = s.t_us;
    e.x_m = s.x(kX);
    e.y_m = s.x(kY);
    e.yaw_rad = s.x(kYaw);
    e.speed_mps = s.x(kV);
    e.yaw_rate_radps = s.x(kR);
    e.gyro_bias_radps = s.x(kB);
    e.covariance = s.p.topLeftCorner<6, 6>();
    e.gnss_bias_m = s.x.segment<2>(kGe);
    e.gnss_bias_covariance = s.p.block<2, 2>(kGe, kGe);
    e.position_initialised = s.position_initialised;
    e.heading_initialised = s.heading_initialised;
    return e;
  }
};

// ---------------------------------------------------------------------------------------------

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
  m.base.x(kYaw) = Wrap(state(kYaw));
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
  sym.yaw_rad = Wrap(sym.yaw_rad);
  return impl_->Add(s.t_us, sym, EkfSource::kMapMatch, false);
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

Eigen::Vector2d RobotEkf::ToEnu(double lat_deg, double lon_deg, double alt_m) const {
  double e = 0.0, n = 0.0, u = 0.0;
  impl_->enu.Forward(lat_deg, lon_deg, alt_m, e, n, u);
  return {e, n};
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
