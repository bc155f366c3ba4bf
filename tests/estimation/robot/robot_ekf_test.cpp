#include "autopilot/estimation/robot_ekf.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <variant>
#include <vector>

namespace autopilot::estimation {
namespace {

using Vector6 = RobotEkf::Vector6;
using Matrix6 = RobotEkf::Matrix6;
constexpr double kPi = std::numbers::pi;

double Wrap(double a) {
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

// Central differences of f at x, columns per state component.
template <int M, class F>
Eigen::Matrix<double, M, 6> Numeric(const F& f, const Vector6& x, bool wrap_last = false) {
  Eigen::Matrix<double, M, 6> j;
  for (int c = 0; c < 6; ++c) {
    const double h = 1e-6;
    Vector6 a = x, b = x;
    a(c) += h;
    b(c) -= h;
    Eigen::Matrix<double, M, 1> d = f(a) - f(b);
    if (wrap_last) d(M - 1) = Wrap(d(M - 1));
    j.col(c) = d / (2 * h);
  }
  return j;
}

Vector6 SomeState(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vector6 x;
  x << 10 * u(rng), 10 * u(rng), 3 * u(rng), 2 * u(rng), 0.8 * u(rng), 0.05 * u(rng);
  return x;
}

TEST(RobotEkfModels, JacobiansMatchNumericalDerivatives) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const Vector6 x = SomeState(rng);
    const double g = 0.7 * std::uniform_real_distribution<double>(-1, 1)(rng);
    const double dt = 0.01 + 0.05 * trial / 50.0;
    const auto motion = [&](const Vector6& s) { return RobotEkf::Motion(s, g, dt); };
    // Yaw (component 2) wraps: difference it through Wrap.
    Eigen::Matrix<double, 6, 6> num;
    for (int c = 0; c < 6; ++c) {
      Vector6 a = x, b = x;
      a(c) += 1e-6;
      b(c) -= 1e-6;
      Vector6 d = motion(a) - motion(b);
      d(2) = Wrap(d(2));
      num.col(c) = d / 2e-6;
    }
    EXPECT_LT((RobotEkf::MotionJacobian(x, g, dt) - num).cwiseAbs().maxCoeff(), 1e-6) << trial;

    for (double T : {0.001, 0.14, 0.5, 2.0}) {
      Vector6 xr = x;
      if (trial % 5 == 0) xr(4) = 1e-7;  // The small-angle branch of the arc terms.
      const auto rel = [&](const Vector6& s) { return RobotEkf::RelativeModel(s, T); };
      EXPECT_LT(
          (RobotEkf::RelativeJacobian(xr, T) - Numeric<3>(rel, xr, true)).cwiseAbs().maxCoeff(),
          1e-6)
          << trial << " T=" << T;
    }
    Eigen::Matrix<double, 6, 6> num_ctr;
    for (int c = 0; c < 6; ++c) {
      Vector6 a = x, b = x;
      a(c) += 1e-6;
      b(c) -= 1e-6;
      Vector6 d = RobotEkf::MotionWithoutGyro(a, dt) - RobotEkf::MotionWithoutGyro(b, dt);
      d(2) = Wrap(d(2));
      num_ctr.col(c) = d / 2e-6;
    }
    EXPECT_LT((RobotEkf::MotionWithoutGyroJacobian(x, dt) - num_ctr).cwiseAbs().maxCoeff(), 1e-6)
        << trial;
    const auto pos = [&](const Vector6& s) { return RobotEkf::GnssPositionModel(s, 0.3, -0.1); };
    EXPECT_LT(
        (RobotEkf::GnssPositionJacobian(x, 0.3, -0.1) - Numeric<2>(pos, x)).cwiseAbs().maxCoeff(),
        1e-6);
    const auto vel = [&](const Vector6& s) { return RobotEkf::VelocityModel(s); };
    EXPECT_LT((RobotEkf::VelocityJacobian(x) - Numeric<2>(vel, x)).cwiseAbs().maxCoeff(), 1e-6);
  }
}

TEST(RobotEkfModels, RelativeModelIsTheIntegratedArc) {
  // Constant v, r over T from the motion model in fine steps equals the closed-form arc.
  Vector6 x;
  x << 0, 0, 0, 1.5, 0.6, 0.0;
  Vector6 s = x;
  const double T = 0.7;
  for (int i = 0; i < 7000; ++i) s = RobotEkf::Motion(s, 0.6, T / 7000);
  const Eigen::Vector3d rel = RobotEkf::RelativeModel(x, T);
  EXPECT_NEAR(rel(0), s(0), 1e-6);
  EXPECT_NEAR(rel(1), s(1), 1e-6);
  EXPECT_NEAR(rel(2), s(2), 1e-12);
}

TEST(RobotEkfOptions, ValidateNamesTheBadField) {
  RobotEkf::Options o;
  EXPECT_TRUE(o.Validate().ok());
  o.gnss_max_hdop = -1;
  const core::Status s = o.Validate();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("gnss_max_hdop"), std::string::npos) << s.message();
  o = {};
  o.gate_probability = 1.0;
  EXPECT_FALSE(RobotEkf::Create(o).ok());
}

// ---------------------------------------------------------------------------------------------
// A synthetic run: truth from the filter's own motion model, measurements with known noise.

struct Input {
  int64_t arrival_us = 0;  // When the sample reaches the filter.
  std::variant<ImuSample, GnssSample, SpeedSample, RelativePoseSample> sample;
};

struct Truth {
  int64_t t_us;
  Vector6 x;
};

struct Scenario {
  double duration_s = 30.0;
  double gyro_stddev = 0.005;
  double accel_noise = 0.2;
  double bias_walk = 1e-4;
  double gnss_stddev_m = 1.0;      // White: these fixes have no bias...
  double gnss_bias_state_m = 0.0;  // ...so the filter is told so (gnss_bias_stddev_m).
  double gnss_vel_stddev = 0.3;
  double speed_stddev = 0.1;
  double rel_stddev_m = 0.02, rel_stddev_rad = 0.005;
  bool gnss = true, gnss_velocity = true, speed = true, relative = true;
  bool start_still = false;  // First 3 s standing, then driving.
};

// Origin of the synthetic site and its local conversion through the filter itself.
constexpr double kLat0 = 47.0, kLon0 = 8.0;

RobotEkf::Options OptionsFor(const Scenario& sc) {
  RobotEkf::Options o;
  o.origin_lat_deg = kLat0;
  o.origin_lon_deg = kLon0;
  o.gyro_stddev_radps = sc.gyro_stddev;
  o.accel_noise_mps2 = sc.accel_noise;
  o.gyro_bias_walk_radps_per_sqrt_s = sc.bias_walk;
  o.position_walk_m_per_sqrt_s = 0.0;
  o.gnss_velocity_stddev_mps = sc.gnss_vel_stddev;
  o.gnss_bias_stddev_m = sc.gnss_bias_state_m;
  o.gnss_residual_stddev_m = 0.0;  // the synthetic fixes' noise is white
  o.use_magnetometer = false;
  return o;
}

// Inverse of the filter's ENU conversion by Newton steps (the filter is the only converter here).
void EnuToGeodetic(const RobotEkf& ekf, const Eigen::Vector2d& enu, double& lat, double& lon) {
  lat = kLat0;
  lon = kLon0;
  for (int i = 0; i < 5; ++i) {
    const Eigen::Vector2d p = ekf.ToEnu(lat, lon);
    const Eigen::Vector2d pe = ekf.ToEnu(lat, lon + 1e-6);
    const Eigen::Vector2d pn = ekf.ToEnu(lat + 1e-6, lon);
    Eigen::Matrix2d j;
    j.col(0) = (pn - p) / 1e-6;
    j.col(1) = (pe - p) / 1e-6;
    const Eigen::Vector2d d = j.inverse() * (enu - p);
    lat += d(0);
    lon += d(1);
  }
}

struct SimRun {
  std::vector<Input> inputs;
  std::vector<Truth> truth;
  Vector6 x0_est;
  Matrix6 p0;
};

SimRun Simulate(const Scenario& sc, const RobotEkf& conv, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  SimRun run;
  Vector6 x;
  x << 5.0, -3.0, 0.4, sc.start_still ? 0.0 : 1.5, 0.0, 0.01 * n01(rng);
  Vector6 sd;
  sd << 1.0, 1.0, 0.05, 0.1, sc.gyro_stddev, 0.005;
  run.p0 = sd.cwiseAbs2().asDiagonal();
  run.x0_est = x;
  for (int i = 0; i < 6; ++i) run.x0_est(i) += sd(i) * n01(rng);
  const int64_t dt_us = 10000;
  const double dt = 1e-2;
  const int steps = static_cast<int>(sc.duration_s / dt);
  Vector6 last_rel_pose = x;
  int64_t last_rel_t = 0;
  for (int k = 1; k <= steps; ++k) {
    const int64_t t = k * dt_us;
    const double ts = k * dt;
    // Yaw rate profile: gentle S-curves.
    const double w_true = 0.25 * std::sin(0.2 * ts) + 0.1 * std::sin(0.9 * ts);
    const double g_true = w_true + x(5);
    const Vector6 prev = x;
    x = RobotEkf::Motion(x, g_true, dt);
    if (sc.start_still && ts < 3.0) {
      x = prev;
      x(4) = 0.0;
    } else if (sc.start_still && ts - dt < 3.0) {
      x(3) = 1.5;
    } else {
      x(3) += sc.accel_noise * std::sqrt(dt) * n01(rng);
    }
    x(5) += sc.bias_walk * std::sqrt(dt) * n01(rng);
    run.truth.push_back({t, x});

    ImuSample imu;
    imu.t_us = t;
    const double w_meas = (sc.start_still && ts < 3.0) ? x(5) : g_true;
    imu.gyro_z_radps = w_meas + sc.gyro_stddev * n01(rng);
    run.inputs.push_back({t, imu});

    if (sc.speed && k % 5 == 2) {
      SpeedSample s;
      s.t_us = t - 1700;
      s.speed_mps = x(3) + sc.speed_stddev * n01(rng);
      s.variance_m2ps2 = sc.speed_stddev * sc.speed_stddev;
      run.inputs.push_back({t, s});
    }
    if (sc.gnss && k % 20 == 7) {
      GnssSample g;
      g.t_us = t - 3100;  // Between IMU samples: exercises split predictions.
      const Eigen::Vector2d p(x(0) + sc.gnss_stddev_m * n01(rng),
                              x(1) + sc.gnss_stddev_m * n01(rng));
      EnuToGeodetic(conv, p, g.lat_deg, g.lon_deg);
      g.fix_quality = 1;
      g.satellites = 9;
      g.hdop = 1.0;
      // The receiver's own estimate covers its whole error (a bias included, when the filter
      // is told to expect one).
      g.position_stddev_m = std::hypot(sc.gnss_stddev_m, sc.gnss_bias_state_m);
      g.has_rmc = true;
      g.rmc_valid = true;
      g.rmc_mode = 'A';
      if (sc.gnss_velocity) {
        const double ve = x(3) * std::cos(x(2)) + sc.gnss_vel_stddev * n01(rng);
        const double vn = x(3) * std::sin(x(2)) + sc.gnss_vel_stddev * n01(rng);
        g.has_velocity = true;
        g.speed_mps = std::hypot(ve, vn);
        g.course_rad = std::atan2(ve, vn);  // Clockwise from north.
        if (g.course_rad < 0) g.course_rad += 2 * kPi;
      }
      run.inputs.push_back({t, g});
    }
    if (sc.relative && k % 14 == 0) {
      if (last_rel_t > 0) {
        // The true increment over the interval, with noise of the stated covariance.
        const double c = std::cos(last_rel_pose(2)), s = std::sin(last_rel_pose(2));
        const Eigen::Vector2d d(x(0) - last_rel_pose(0), x(1) - last_rel_pose(1));
        RelativePoseSample r;
        r.t0_us = last_rel_t;
        r.t1_us = t;
        r.dx_m = c * d.x() + s * d.y() + sc.rel_stddev_m * n01(rng);
        r.dy_m = -s * d.x() + c * d.y() + sc.rel_stddev_m * n01(rng);
        r.dyaw_rad = Wrap(x(2) - last_rel_pose(2)) + sc.rel_stddev_rad * n01(rng);
        r.covariance =
            Eigen::Vector3d(sc.rel_stddev_m * sc.rel_stddev_m, sc.rel_stddev_m * sc.rel_stddev_m,
                            sc.rel_stddev_rad * sc.rel_stddev_rad)
                .asDiagonal();
        run.inputs.push_back({t, r});
      }
      last_rel_pose = x;
      last_rel_t = t;
    }
  }
  return run;
}

bool Deliver(RobotEkf& ekf, const Input& in) {
  return std::visit(
      [&](const auto& s) {
        using T = std::decay_t<decltype(s)>;
        if constexpr (std::is_same_v<T, ImuSample>) return ekf.AddImu(s);
        if constexpr (std::is_same_v<T, GnssSample>) return ekf.AddGnss(s);
        if constexpr (std::is_same_v<T, SpeedSample>) return ekf.AddSpeed(s);
        if constexpr (std::is_same_v<T, RelativePoseSample>) return ekf.AddRelativePose(s);
      },
      in.sample);
}

std::unique_ptr<RobotEkf> MakeEkf(const RobotEkf::Options& o) {
  auto ekf = RobotEkf::Create(o);
  EXPECT_TRUE(ekf.ok()) << ekf.status().ToString();
  return std::move(ekf).value();
}

void Sort(std::vector<Input>& inputs) {
  std::stable_sort(inputs.begin(), inputs.end(),
                   [](const Input& a, const Input& b) { return a.arrival_us < b.arrival_us; });
}

int64_t SampleTime(const Input& in) {
  return std::visit(
      [](const auto& s) {
        using T = std::decay_t<decltype(s)>;
        if constexpr (std::is_same_v<T, RelativePoseSample>) {
          return s.t1_us;
        } else {
          return s.t_us;
        }
      },
      in.sample);
}

// Samples in sample-time order: what a filter without latency would see.
std::vector<Input> InSampleOrder(std::vector<Input> inputs) {
  std::stable_sort(inputs.begin(), inputs.end(),
                   [](const Input& a, const Input& b) { return SampleTime(a) < SampleTime(b); });
  return inputs;
}

// Drops what arrives after the run ends (the robot stopped listening).
void Truncate(std::vector<Input>& inputs, int64_t end_us) {
  inputs.erase(std::remove_if(inputs.begin(), inputs.end(),
                              [&](const Input& in) { return in.arrival_us > end_us; }),
               inputs.end());
}

// Delays one kind of sample by `delay_us` (arrival only; sample times stay).
template <class T>
void Delay(std::vector<Input>& inputs, int64_t delay_us) {
  for (Input& in : inputs) {
    if (std::holds_alternative<T>(in.sample)) in.arrival_us += delay_us;
  }
  Sort(inputs);
}

// Without and with the GNSS bias state.
TEST(RobotEkf, OutOfOrderFusionEqualsInOrderFusion) {
  for (const double bias_state_m : {0.0, 2.0}) {
    SCOPED_TRACE(bias_state_m);
    Scenario sc;
    sc.duration_s = 20.0;
    sc.gnss_bias_state_m = bias_state_m;
    auto conv = MakeEkf(OptionsFor(sc));
    SimRun run = Simulate(sc, *conv, 11);

    auto in_order = MakeEkf(OptionsFor(sc));
    ASSERT_TRUE(in_order->Reset(0, run.x0_est, run.p0));
    for (const Input& in : InSampleOrder(run.inputs)) Deliver(*in_order, in);

    // Late GNSS (0.8 s), late ICP (0.35 s) and speed samples arriving in reverse pairs.
    std::vector<Input> late = run.inputs;
    Delay<GnssSample>(late, 800000);
    Delay<RelativePoseSample>(late, 350000);
    for (size_t i = 0; i + 1 < late.size(); ++i) {
      if (std::holds_alternative<SpeedSample>(late[i].sample) &&
          std::holds_alternative<ImuSample>(late[i + 1].sample)) {
        std::swap(late[i], late[i + 1]);
        ++i;
      }
    }
    auto out_of_order = MakeEkf(OptionsFor(sc));
    ASSERT_TRUE(out_of_order->Reset(0, run.x0_est, run.p0));
    for (const Input& in : late) Deliver(*out_of_order, in);

    const int64_t t_end = run.truth.back().t_us;
    const EkfEstimate a = in_order->Estimate(t_end);
    const EkfEstimate b = out_of_order->Estimate(t_end);
    ASSERT_TRUE(a.valid && b.valid);
    EXPECT_NEAR(a.x_m, b.x_m, 1e-9);
    EXPECT_NEAR(a.y_m, b.y_m, 1e-9);
    EXPECT_NEAR(a.yaw_rad, b.yaw_rad, 1e-9);
    EXPECT_NEAR(a.speed_mps, b.speed_mps, 1e-9);
    EXPECT_NEAR(a.gyro_bias_radps, b.gyro_bias_radps, 1e-9);
    EXPECT_LT((a.covariance - b.covariance).cwiseAbs().maxCoeff(), 1e-9);
    // An estimate back in time (inside the history) agrees too.
    const EkfEstimate a5 = in_order->Estimate(t_end - 5000000);
    const EkfEstimate b5 = out_of_order->Estimate(t_end - 5000000);
    EXPECT_NEAR(a5.x_m, b5.x_m, 1e-9);
    EXPECT_NEAR(a5.yaw_rad, b5.yaw_rad, 1e-9);

    const EkfHealth ha = in_order->Health();
    const EkfHealth hb = out_of_order->Health();
    const auto& ga = ha.sources[static_cast<size_t>(EkfSource::kGnssPosition)].counters;
    const auto& gb = hb.sources[static_cast<size_t>(EkfSource::kGnssPosition)].counters;
    EXPECT_EQ(ga.accepted, gb.accepted);
    EXPECT_EQ(ga.gated, gb.gated);
    EXPECT_EQ(ga.out_of_order, 0);
    EXPECT_EQ(gb.out_of_order, gb.received);  // Every GNSS fix arrived after newer IMU samples.
    EXPECT_GT(gb.accepted, 90);
    EXPECT_GT(hb.repropagations, 0);
    EXPECT_EQ(ha.repropagations, 0);
    // And it is a good estimate, not merely the same one.
    EXPECT_NEAR(a.x_m, run.truth.back().x(0), 1.5);
    EXPECT_NEAR(a.y_m, run.truth.back().x(1), 1.5);
    EXPECT_LT((a.gnss_bias_m - b.gnss_bias_m).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(RobotEkf, LaggingSourceIsDetectedCountedAndDoesNotStopTheFilter) {
  Scenario sc;
  sc.duration_s = 30.0;
  auto conv = MakeEkf(OptionsFor(sc));
  SimRun run = Simulate(sc, *conv, 12);

  // GNSS 10 s late (inside the 12 s horizon): fused at its time, reported lagging.
  {
    std::vector<Input> in = run.inputs;
    Delay<GnssSample>(in, 10000000);
    Truncate(in, run.truth.back().t_us);
    auto ekf = MakeEkf(OptionsFor(sc));
    ASSERT_TRUE(ekf->Reset(0, run.x0_est, run.p0));
    for (const Input& i : in) Deliver(*ekf, i);
    const EkfHealth h = ekf->Health();
    const auto& g = h.sources[static_cast<size_t>(EkfSource::kGnssPosition)];
    EXPECT_TRUE(g.lagging);
    EXPECT_NEAR(g.lag_mean_s, 10.0, 0.2);
    EXPECT_EQ(g.counters.too_old, 0);
    EXPECT_GT(g.counters.accepted, 90);  // 100 fixes of 20 s arrive before the end.
    EXPECT_NE(h.lagging_sources.find("gnss_position"), std::string::npos) << h.lagging_sources;
    const EkfEstimate e = ekf->Estimate(run.truth.back().t_us);
    EXPECT_NEAR(e.x_m, run.truth.back().x(0), 3.0);
    EXPECT_NEAR(e.y_m, run.truth.back().x(1), 3.0);
  }
  // GNSS 15 s late (beyond max_delay_s = 12 s): dropped and counted; IMU, ICP and speed go on.
  {
    std::vector<Input> in = run.inputs;
    Delay<GnssSample>(in, 15000000);
    Truncate(in, run.truth.back().t_us);
    auto ekf = MakeEkf(OptionsFor(sc));
    ASSERT_TRUE(ekf->Reset(0, run.x0_est, run.p0));
    int imu_applied = 0;
    for (const Input& i : in) {
      const bool ok = Deliver(*ekf, i);
      if (std::holds_alternative<ImuSample>(i.sample) && ok) ++imu_applied;
    }
    const EkfHealth h = ekf->Health();
    const auto& g = h.sources[static_cast<size_t>(EkfSource::kGnssPosition)];
    EXPECT_TRUE(g.lagging);
    EXPECT_EQ(g.counters.accepted, 0);
    EXPECT_EQ(g.counters.too_old, g.counters.received);
    EXPECT_GE(g.counters.received, 75);  // The fixes of the first 15 s.
    EXPECT_FALSE(g.in_use);
    EXPECT_EQ(imu_applied, static_cast<int>(run.truth.size()));
    EXPECT_TRUE(h.sources[static_cast<size_t>(EkfSource::kRelativePose)].in_use);
    EXPECT_EQ(ekf->Latest().t_us, run.truth.back().t_us);
    // Dead reckoning on ICP + speed + gyro: still a bounded estimate after 30 s.
    const EkfEstimate e = ekf->Latest();
    EXPECT_NEAR(e.x_m, run.truth.back().x(0), 10.0);
    EXPECT_NEAR(e.y_m, run.truth.back().x(1), 10.0);
  }
}

TEST(RobotEkf, ImuLossFallsBackToConstantTurnRateAndIsReported) {
  Scenario sc;
  sc.duration_s = 30.0;
  sc.gnss = false;  // Dead reckoning on ICP + wheel speed only: the hard case.
  auto conv = MakeEkf(OptionsFor(sc));
  SimRun run = Simulate(sc, *conv, 16);
  auto ekf = MakeEkf(OptionsFor(sc));
  ASSERT_TRUE(ekf->Reset(0, run.x0_est, run.p0));
  const int64_t lost_us = 10000000;  // The IMU dies at 10 s; the shell's clock goes on.
  for (const Input& in : run.inputs) {
    ekf->AdvanceTo(in.arrival_us);
    if (std::holds_alternative<ImuSample>(in.sample) && in.arrival_us > lost_us) continue;
    Deliver(*ekf, in);
  }
  const EkfHealth h = ekf->Health();
  EXPECT_FALSE(h.converged);
  EXPECT_NE(h.reason.find("IMU silent for 20.00 s"), std::string::npos) << h.reason;
  const auto& rel = h.sources[static_cast<size_t>(EkfSource::kRelativePose)];
  EXPECT_TRUE(rel.in_use);
  EXPECT_GT(rel.counters.accepted,
            static_cast<int64_t>(0.95 * static_cast<double>(rel.counters.received)));
  // The S-curves go on for 20 s without a gyro: ICP's yaw increments carry the heading.
  const EkfEstimate e = ekf->Latest();
  const Vector6& truth = run.truth.back().x;
  std::printf("IMU lost for 20 s, ICP + speed only: yaw error %.3f rad, position error %.2f m\n",
              std::abs(Wrap(e.yaw_rad - truth(2))), std::hypot(e.x_m - truth(0), e.y_m - truth(1)));
  EXPECT_LT(std::abs(Wrap(e.yaw_rad - truth(2))), 0.1);
  EXPECT_LT(std::hypot(e.x_m - truth(0), e.y_m - truth(1)), 3.0);
  EXPECT_NEAR(e.yaw_rate_radps, truth(4), 0.1);
}

TEST(RobotEkf, BeatsRawGnssAndRidesOutAGnssOutage) {
  Scenario sc;
  sc.duration_s = 120.0;
  sc.gnss_stddev_m = 2.1;  // ~2.5 m CEP (CEP = 1.18 sigma for a circular Gaussian).
  auto conv = MakeEkf(OptionsFor(sc));
  SimRun run = Simulate(sc, *conv, 17);
  auto ekf = MakeEkf(OptionsFor(sc));
  ASSERT_TRUE(ekf->Reset(0, run.x0_est, run.p0));
  const int64_t outage_begin = 40000000, outage_end = 100000000;  // 60 s without GNSS.
  double ekf_sq = 0.0, gnss_sq = 0.0;
  int ekf_n = 0, gnss_n = 0;
  double prev_sd = 0.0, max_outage_err = 0.0, sd_begin = 0.0, sd_end = 0.0;
  bool sd_smooth = true;
  double err_3s_after = 1e9;
  size_t ti = 0;
  for (const Input& in : run.inputs) {
    if (const auto* g = std::get_if<GnssSample>(&in.sample)) {
      if (g->t_us >= outage_begin && g->t_us < outage_end) continue;
      const Eigen::Vector2d p = conv->ToEnu(g->lat_deg, g->lon_deg);
      const Vector6& tr = run.truth[static_cast<size_t>(in.arrival_us / 10000 - 1)].x;
      gnss_sq += (p - tr.head<2>()).squaredNorm();
      ++gnss_n;
    }
    Deliver(*ekf, in);
    if (!std::holds_alternative<ImuSample>(in.sample)) continue;
    const Truth& tr = run.truth[ti++];
    if (tr.t_us % 500000 != 0) continue;
    const EkfEstimate e = ekf->Estimate(tr.t_us);
    const double err = std::hypot(e.x_m - tr.x(0), e.y_m - tr.x(1));
    const double sd = std::sqrt(e.covariance(0, 0) + e.covariance(1, 1));
    if (tr.t_us >= outage_begin && tr.t_us < outage_end) {
      // Speed / ICP updates may trim it a little through correlations; no step drops.
      if (sd < 0.98 * prev_sd) sd_smooth = false;
      if (sd_begin == 0.0) sd_begin = sd;
      sd_end = sd;
      max_outage_err = std::max(max_outage_err, err);
      EXPECT_LT(err, 3.0 * sd + 0.5) << "outside its covariance at " << tr.t_us;
    } else if (tr.t_us > 10000000) {
      ekf_sq += err * err;
      ++ekf_n;
    }
    if (tr.t_us == outage_end + 3000000) err_3s_after = err;
    prev_sd = sd;
  }
  const double ekf_rmse = std::sqrt(ekf_sq / ekf_n), gnss_rmse = std::sqrt(gnss_sq / gnss_n);
  std::printf(
      "GNSS 2.5 m CEP: raw RMSE %.2f m, EKF RMSE %.2f m; 60 s outage: max error %.2f m, "
      "3 s after return %.2f m\n",
      gnss_rmse, ekf_rmse, max_outage_err, err_3s_after);
  EXPECT_LT(ekf_rmse, 0.5 * gnss_rmse);
  EXPECT_TRUE(sd_smooth);             // Uncertainty grows smoothly through the outage...
  EXPECT_GT(sd_end, 3.0 * sd_begin);  // ...and substantially.
  // 90 m of dead reckoning on gyro + ICP (0.005 rad per increment) + wheel speed.
  EXPECT_LT(max_outage_err, 10.0);
  EXPECT_LT(err_3s_after, 2.0);
}

// The lidar odometry held still for 20 s (a person walking 1 m behind the car at its speed:
// ICP fits them and reads no motion, as sure of it as ever) while the GNSS Doppler says 1.5
// m/s. Fused at face value, 7 increments a second outweigh 5 Doppler fixes; with the
// covariance scaled by the increments' recent NIS (covariance matching) the speed holds.
TEST(RobotEkf, ARelativeSourceThatReadsNoMotionIsOutweighedOnceItsInnovationsShowIt) {
  Scenario sc;
  sc.duration_s = 40.0;
  sc.speed = false;  // no wheel speed: the Doppler and the odometry only
  sc.gnss_vel_stddev = 0.1;
  auto conv = MakeEkf(OptionsFor(sc));
  SimRun run = Simulate(sc, *conv, 23);
  const int64_t still_from = 15000000, still_to = 35000000;
  for (Input& in : run.inputs) {
    if (auto* r = std::get_if<RelativePoseSample>(&in.sample)) {
      if (r->t0_us >= still_from && r->t1_us <= still_to) r->dx_m = r->dy_m = 0.0;
    }
  }
  const auto run_with = [&](int window) {
    RobotEkf::Options o = OptionsFor(sc);
    o.relative_nis_window = window;
    auto ekf = MakeEkf(o);
    EXPECT_TRUE(ekf->Reset(0, run.x0_est, run.p0));
    double speed_err = 0.0, pos_err = 0.0;
    int n = 0;
    size_t ti = 0;
    for (const Input& in : run.inputs) {
      Deliver(*ekf, in);
      if (!std::holds_alternative<ImuSample>(in.sample)) continue;
      const Truth& tr = run.truth[ti++];
      if (tr.t_us < still_from + 5000000 || tr.t_us > still_to || tr.t_us % 100000 != 0) continue;
      const EkfEstimate e = ekf->Estimate(tr.t_us);
      speed_err += std::abs(e.speed_mps - tr.x(3));
      pos_err = std::hypot(e.x_m - tr.x(0), e.y_m - tr.x(1));
      ++n;
    }
    return std::make_pair(speed_err / n, pos_err);
  };
  const auto [plain_speed, plain_pos] = run_with(0);
  const auto [matched_speed, matched_pos] = run_with(14);
  std::printf(
      "odometry held still 20 s at 1.5 m/s: mean speed error %.3f m/s, position error at the end "
      "%.2f m; with covariance matching %.3f m/s, %.2f m\n",
      plain_speed, plain_pos, matched_speed, matched_pos);
  EXPECT_GT(plain_speed, 0.1);
  EXPECT_LT(matched_speed, 0.5 * plain_speed);
  EXPECT_LT(matched_pos, 0.25 * plain_pos);  // 0.22 with the bias statistic, 0.29 without it
}

TEST(RobotEkf, LidarOdometryTenSecondsLateStillEstimates) {
  Scenario sc;
  sc.duration_s = 30.0;
  auto conv = MakeEkf(OptionsFor(sc));
  SimRun run = Simulate(sc, *conv, 18);
  std::vector<Input> in = run.inputs;
  Delay<RelativePoseSample>(in, 10000000);
  Truncate(in, run.truth.back().t_us);
  auto ekf = MakeEkf(OptionsFor(sc));
  ASSERT_TRUE(ekf->Reset(0, run.x0_est, run.p0));
  for (const Input& i : in) {
    ekf->AdvanceTo(i.arrival_us);
    Deliver(*ekf, i);
  }
  const EkfHealth h = ekf->Health();
  const auto& rel = h.sources[static_cast<size_t>(EkfSource::kRelativePose)];
  EXPECT_TRUE(rel.lagging);
  EXPECT_NEAR(rel.lag_mean_s, 10.0, 0.2);
  EXPECT_EQ(rel.counters.out_of_order, rel.counters.received);
  EXPECT_GT(rel.counters.accepted,
            static_cast<int64_t>(0.95 * static_cast<double>(rel.counters.received)));
  EXPECT_TRUE(h.converged) << h.reason;
  const EkfEstimate e = ekf->Latest();
  EXPECT_NEAR(e.x_m, run.truth.back().x(0), 1.5);
  EXPECT_NEAR(e.y_m, run.truth.back().x(1), 1.5);
  EXPECT_LT(std::abs(Wrap(e.yaw_rad - run.truth.back().x(2))), 0.05);
}

TEST(RobotEkf, ClockAheadIsRejected) {
  Scenario sc;
  auto ekf = MakeEkf(OptionsFor(sc));
  Vector6 x = Vector6::Zero();
  ASSERT_TRUE(ekf->Reset(0, x, Matrix6::Identity() * 0.1));
  ImuSample imu;
  imu.t_us = 1000000;
  ekf->AddImu(imu);
  SpeedSample s;
  s.t_us = 5000000;  // 4 s ahead of the IMU.
  EXPECT_FALSE(ekf->AddSpeed(s));
  EXPECT_EQ(ekf->Health().sources[static_cast<size_t>(EkfSource::kSpeed)].counters.rejected_clock,
            1);
}

TEST(RobotEkf, GatingCountsOutliersAndKeepsGoodSamples) {
  Scenario sc;
  sc.duration_s = 10.0;
  auto conv = MakeEkf(OptionsFor(sc));
  SimRun run = Simulate(sc, *conv, 13);
  auto ekf = MakeEkf(OptionsFor(sc));
  ASSERT_TRUE(ekf->Reset(0, run.x0_est, run.p0));
  int gnss_seen = 0, speed_seen = 0;
  for (Input in : run.inputs) {
    if (auto* g = std::get_if<GnssSample>(&in.sample)) {
      if (++gnss_seen == 20) g->lat_deg += 100.0 / 111000.0;  // One 100 m outlier.
    }
    if (auto* s = std::get_if<SpeedSample>(&in.sample)) {
      if (++speed_seen == 50) s->speed_mps += 5.0;  // One 5 m/s outlier (50 sigma).
    }
    Deliver(*ekf, in);
  }
  const EkfHealth h = ekf->Health();
  const auto& g = h.sources[static_cast<size_t>(EkfSource::kGnssPosition)].counters;
  const auto& s = h.sources[static_cast<size_t>(EkfSource::kSpeed)].counters;
  EXPECT_EQ(g.gated, 1);
  EXPECT_EQ(g.accepted, g.received - 1);
  EXPECT_GE(s.gated, 1);
  EXPECT_LE(s.gated, 3);  // 99.9 % gate: ~0.2 false alarms expected in 200 samples.
  EXPECT_GT(s.accepted, 190);
  const EkfEstimate e = ekf->Latest();
  EXPECT_NEAR(e.x_m, run.truth.back().x(0), 1.5);
}

TEST(RobotEkf, GnssQualityGateRejectsBadFixes) {
  Scenario sc;
  auto ekf = MakeEkf(OptionsFor(sc));
  ImuSample imu;
  imu.t_us = 1000;
  ekf->AddImu(imu);
  GnssSample g;
  g.t_us = 2000;
  g.lat_deg = kLat0;
  g.lon_deg = kLon0;
  g.fix_quality = 1;
  g.satellites = 9;
  g.hdop = 1.0;
  auto bad = [&](auto mutate) {
    GnssSample b = g;
    mutate(b);
    b.t_us += 1000;
    g.t_us = b.t_us;
    return ekf->AddGnss(b);
  };
  EXPECT_FALSE(bad([](GnssSample& b) { b.fix_quality = 0; }));
  EXPECT_FALSE(bad([](GnssSample& b) { b.fix_quality = 6; }));
  EXPECT_FALSE(bad([](GnssSample& b) { b.satellites = 3; }));
  EXPECT_FALSE(bad([](GnssSample& b) { b.hdop = 12.0; }));
  EXPECT_FALSE(bad([](GnssSample& b) {
    b.has_rmc = true;
    b.rmc_valid = false;
  }));
  EXPECT_FALSE(bad([](GnssSample& b) {
    b.has_rmc = true;
    b.rmc_valid = true;
    b.rmc_mode = 'E';
  }));
  EXPECT_FALSE(bad([](GnssSample& b) { b.lat_deg = std::nan(""); }));
  EXPECT_FALSE(ekf->Health().position_initialised);
  EXPECT_TRUE(bad([](GnssSample&) {}));
  EXPECT_TRUE(bad([](GnssSample& b) {  // RMC without a mode field (NMEA < 2.3).
    b.has_rmc = true;
    b.rmc_valid = true;
  }));
  const EkfHealth h = ekf->Health();
  EXPECT_TRUE(h.position_initialised);
  EXPECT_EQ(h.sources[static_cast<size_t>(EkfSource::kGnssPosition)].counters.rejected_quality, 7);
  EXPECT_FALSE(h.converged);
  EXPECT_NE(h.reason.find("no heading yet"), std::string::npos) << h.reason;
}

TEST(RobotEkf, GnssJumpIsRejectedThenReacceptedWhenItPersists) {
  Scenario sc;
  sc.duration_s = 30.0;
  auto conv = MakeEkf(OptionsFor(sc));
  SimRun run = Simulate(sc, *conv, 14);
  RobotEkf::Options o = OptionsFor(sc);
  auto ekf = MakeEkf(o);
  ASSERT_TRUE(ekf->Reset(0, run.x0_est, run.p0));
  const double shift_m = 25.0;  // From 15 s on the receiver reports 25 m north (a datum jump).
  int gated_after_jump = 0;
  int64_t reaccepted_t = 0;
  for (Input in : run.inputs) {
    if (auto* g = std::get_if<GnssSample>(&in.sample); g && g->t_us >= 15000000) {
      Eigen::Vector2d p = conv->ToEnu(g->lat_deg, g->lon_deg);
      p.y() += shift_m;
      EnuToGeodetic(*conv, p, g->lat_deg, g->lon_deg);
      const auto before = ekf->Health().sources[1].counters;
      Deliver(*ekf, in);
      const auto after = ekf->Health().sources[1].counters;
      if (after.gated > before.gated) ++gated_after_jump;
      if (after.jump_reaccepted > before.jump_reaccepted && reaccepted_t == 0)
        reaccepted_t = g->t_us;
      continue;
    }
    Deliver(*ekf, in);
  }
  const auto c = ekf->Health().sources[static_cast<size_t>(EkfSource::kGnssPosition)].counters;
  EXPECT_EQ(c.jump_reaccepted, 1);
  // Rejected while it could be an outlier: at least persist_fixes and persist_s worth.
  EXPECT_GE(gated_after_jump, o.gnss_jump_persist_fixes - 1);
  EXPECT_GE(reaccepted_t - 15000000, static_cast<int64_t>(o.gnss_jump_persist_s * 1e6));
  EXPECT_LT(reaccepted_t - 15000000, 6000000);
  // Afterwards the filter follows the new position.
  const EkfEstimate e = ekf->Latest();
  EXPECT_NEAR(e.y_m, run.truth.back().x(1) + shift_m, 2.0);
  EXPECT_NEAR(e.x_m, run.truth.back().x(0), 2.0);
}

// A GNSS biased 4 m east and 3 m north (multipath beside a building, a slowly wandering bias),
// the start known to 10 m only: map-matched poses at the truth from 10 s to `map_until_s` pull
// the filter onto the map. With the bias as a state (`bias_state_m` > 0) the filter learns it
// there and keeps the estimate on the truth after the matches end; one whose covariance pins
// only y (a lone east-west wall) corrects y alone.
struct MapRun {
  EkfEstimate end;
  Vector6 truth;
  EkfSourceCounters map;
};
MapRun RunWithMapMatches(bool with_map, const Eigen::Matrix3d& map_cov, uint32_t seed,
                         double bias_state_m, double map_until_s = 40.0) {
  Scenario sc;
  sc.duration_s = 40.0;
  sc.gnss_bias_state_m = bias_state_m;
  auto conv = MakeEkf(OptionsFor(sc));
  SimRun run = Simulate(sc, *conv, seed);
  auto ekf = MakeEkf(OptionsFor(sc));
  Matrix6 p0 = run.p0;
  p0(0, 0) = p0(1, 1) = 10.0 * 10.0;
  EXPECT_TRUE(ekf->Reset(0, run.x0_est, p0));
  std::mt19937 rng(seed + 100);
  std::normal_distribution<double> n01(0.0, 1.0);
  const Eigen::LLT<Eigen::Matrix3d> chol(map_cov);
  std::size_t ti = 0;
  int64_t next_map_us = 10'000'000;
  const auto map_until_us = static_cast<int64_t>(map_until_s * 1e6);
  for (Input in : run.inputs) {
    if (auto* g = std::get_if<GnssSample>(&in.sample)) {
      Eigen::Vector2d p = conv->ToEnu(g->lat_deg, g->lon_deg);
      p += Eigen::Vector2d(4.0, 3.0);
      EnuToGeodetic(*conv, p, g->lat_deg, g->lon_deg);
    }
    Deliver(*ekf, in);
    const auto* imu = std::get_if<ImuSample>(&in.sample);
    if (imu == nullptr) continue;
    while (ti + 1 < run.truth.size() && run.truth[ti].t_us < imu->t_us) ++ti;
    if (with_map && run.truth[ti].t_us == imu->t_us && imu->t_us >= next_map_us &&
        imu->t_us <= map_until_us) {
      next_map_us += 500'000;
      const Vector6& x = run.truth[ti].x;
      Eigen::Vector3d noise(n01(rng), n01(rng), n01(rng));
      noise = chol.matrixL() * noise;
      MapPoseSample m;
      m.t_us = run.truth[ti].t_us;
      m.x_m = x(0) + noise(0);
      m.y_m = x(1) + noise(1);
      m.yaw_rad = x(2) + noise(2);
      m.covariance = map_cov;
      ekf->AddMapPose(m);  // false while gated
    }
  }
  return {ekf->Latest(), run.truth.back().x,
          ekf->Health().sources[static_cast<size_t>(EkfSource::kMapMatch)].counters};
}

double EndError(const MapRun& r) {
  return std::hypot(r.end.x_m - r.truth(0), r.end.y_m - r.truth(1));
}

TEST(RobotEkf, MapMatchesHoldTheFilterOnTheMapAgainstABiasedGnss) {
  const Eigen::Matrix3d walls = Eigen::Vector3d(0.05 * 0.05, 0.05 * 0.05, 0.01 * 0.01).asDiagonal();
  const MapRun gnss_only = RunWithMapMatches(false, walls, 21, 3.0);
  const MapRun mapped = RunWithMapMatches(true, walls, 21, 3.0);
  std::printf(
      "[ map match ] end error: GNSS only %.2f m, with map matches %.2f m (%lld accepted, "
      "%lld gated, %lld taken as a jump); GNSS bias learnt (%.2f, %.2f) m, true (4, 3)\n",
      EndError(gnss_only), EndError(mapped), static_cast<long long>(mapped.map.accepted),
      static_cast<long long>(mapped.map.gated), static_cast<long long>(mapped.map.jump_reaccepted),
      mapped.end.gnss_bias_m.x(), mapped.end.gnss_bias_m.y());
  EXPECT_GT(EndError(gnss_only), 3.0);  // nothing tells the bias from the position
  EXPECT_LT(EndError(mapped), 0.3);
  EXPECT_GT(mapped.map.accepted, 40);
  EXPECT_NEAR(mapped.end.gnss_bias_m.x(), 4.0, 0.3);
  EXPECT_NEAR(mapped.end.gnss_bias_m.y(), 3.0, 0.3);

  // A lone east-west wall: y is known to 5 cm, x not at all (50 m).
  const Eigen::Matrix3d wall = Eigen::Vector3d(50.0 * 50.0, 0.05 * 0.05, 0.01 * 0.01).asDiagonal();
  const MapRun lone = RunWithMapMatches(true, wall, 21, 3.0);
  EXPECT_LT(std::abs(lone.end.y_m - lone.truth(1)), 0.3);
  EXPECT_GT(std::abs(lone.end.x_m - lone.truth(0)), 2.0);
  EXPECT_NEAR(lone.end.gnss_bias_m.y(), 3.0, 0.3);
}

// Walls from 10 s to 20 s, then 20 s of open way with only the GNSS and odometry: the bias
// learnt at the walls keeps the estimate on the truth. Fused as white noise (no bias state),
// the same fixes pull it back onto the bias within seconds.
TEST(RobotEkf, TheGnssBiasLearntAtTheWallsCarriesAlongTheWay) {
  const Eigen::Matrix3d walls = Eigen::Vector3d(0.05 * 0.05, 0.05 * 0.05, 0.01 * 0.01).asDiagonal();
  const MapRun with_state = RunWithMapMatches(true, walls, 22, 3.0, 20.0);
  const MapRun white = RunWithMapMatches(true, walls, 22, 0.0, 20.0);
  std::printf(
      "[ gnss bias ] 20 s after the last wall: %.2f m off with the bias state, %.2f m fused as "
      "white noise (bias 5 m)\n",
      EndError(with_state), EndError(white));
  EXPECT_LT(EndError(with_state), 0.6);
  EXPECT_GT(EndError(white), 3.0);
}

// The integrity check. The filter starts 15 m north of the truth (a first fix from multipath)
// and the map matcher locks onto walls that fit there (its poses agree with the filter, 15 m off
// the truth) until the filter moves; then it finds the true walls. The GNSS is right, but with
// the map in use it never moves the estimate: without the check the wrong lock lasts for ever.
// With it, the disagreement is flagged after integrity_window_s, the estimate is not converged
// for integrity_hold_s with the reason, re-localises on the GNSS and the map pins it there.
// Multipath beside a building (10 m for 5 s, or under the alert limit for 25 s) raises no alarm,
// nor does a GNSS jump on a lock it had confirmed.
struct LockRun {
  double end_error_m = 0.0;
  int64_t alarms = 0;
  int64_t gnss_distrusted = 0;
  int64_t first_alarm_us = -1;
  std::string alarm_reason;
  bool converged_at_end = false;
};
// A 40 s drive (seed), and a filter started start_off_m north of where the run's filter
// converged, 1 m std (a first fix from multipath).
struct OffStart {
  std::unique_ptr<RobotEkf> conv;  // the run's filter (its ENU frame)
  SimRun run;
  std::unique_ptr<RobotEkf> ekf;
};
OffStart StartOff(const RobotEkf::Options& o, uint32_t seed, double start_off_m) {
  Scenario sc;
  sc.duration_s = 40.0;
  OffStart r;
  r.conv = MakeEkf(o);
  r.run = Simulate(sc, *r.conv, seed);
  r.ekf = MakeEkf(o);
  Vector6 x0 = r.run.x0_est;
  x0(1) += start_off_m;
  Matrix6 p0 = r.run.p0;
  p0(0, 0) = p0(1, 1) = 1.0;
  EXPECT_TRUE(r.ekf->Reset(0, x0, p0));
  return r;
}

LockRun RunWrongLock(double check_s, double start_off_m, double gnss_off_m, double gnss_off_for_s) {
  RobotEkf::Options o = OptionsFor(Scenario{});
  o.integrity_window_s = check_s;
  OffStart start = StartOff(o, 31, start_off_m);
  RobotEkf* conv = start.conv.get();
  const SimRun& run = start.run;
  RobotEkf* ekf = start.ekf.get();
  std::size_t ti = 0;
  int64_t next_map_us = 500'000;
  LockRun out;
  for (Input in : run.inputs) {
    if (auto* g = std::get_if<GnssSample>(&in.sample);
        g && g->t_us >= 10'000'000 &&
        g->t_us < 10'000'000 + static_cast<int64_t>(gnss_off_for_s * 1e6)) {
      Eigen::Vector2d p = conv->ToEnu(g->lat_deg, g->lon_deg);
      p.y() += gnss_off_m;
      EnuToGeodetic(*conv, p, g->lat_deg, g->lon_deg);
    }
    Deliver(*ekf, in);
    const EkfHealth h = ekf->Health();
    if (h.integrity_alarms > out.alarms) {
      out.alarms = h.integrity_alarms;
      if (out.first_alarm_us < 0) {
        out.first_alarm_us = h.now_us;
        out.alarm_reason = h.reason;
        EXPECT_FALSE(h.converged);
      }
    }
    const auto* imu = std::get_if<ImuSample>(&in.sample);
    if (imu == nullptr) continue;
    while (ti + 1 < run.truth.size() && run.truth[ti].t_us < imu->t_us) ++ti;
    if (run.truth[ti].t_us != imu->t_us || imu->t_us < next_map_us) continue;
    next_map_us += 500'000;
    // The matcher: of the walls that fit (the wrong ones start_off_m north, the true ones), those
    // nearest the estimate, if within its 12 m window.
    const Vector6& x = run.truth[ti].x;
    const EkfEstimate e = ekf->Latest();
    const double wrong_y = x(1) + start_off_m;
    const bool on_wrong = std::abs(e.y_m - wrong_y) < std::abs(e.y_m - x(1));
    const double y = on_wrong ? wrong_y : x(1);
    if (std::hypot(e.x_m - x(0), e.y_m - y) > 12.0) continue;
    MapPoseSample m;
    m.t_us = run.truth[ti].t_us;
    m.x_m = x(0);
    m.y_m = y;
    m.yaw_rad = x(2);
    m.covariance = Eigen::Vector3d(0.05 * 0.05, 0.05 * 0.05, 0.01 * 0.01).asDiagonal();
    ekf->AddMapPose(m);
  }
  const EkfEstimate e = ekf->Latest();
  out.end_error_m = std::hypot(e.x_m - run.truth.back().x(0), e.y_m - run.truth.back().x(1));
  out.converged_at_end = ekf->Health().converged;
  out.gnss_distrusted = ekf->Health().integrity_gnss_distrusted;
  return out;
}

TEST(RobotEkf, AWrongMapLockIsFlaggedAndReLocalisedOnTheGnss) {
  const LockRun off = RunWrongLock(0.0, 15.0, 0.0, 0.0);
  const LockRun on = RunWrongLock(10.0, 15.0, 0.0, 0.0);
  std::printf("[ integrity ] wrong lock 15 m: end error %.2f m without the check, %.2f m with it "
              "(alarm at %.1f s: %s)\n",
              off.end_error_m, on.end_error_m, static_cast<double>(on.first_alarm_us) * 1e-6,
              on.alarm_reason.c_str());
  EXPECT_GT(off.end_error_m, 10.0);  // the map holds the filter on the wrong walls
  EXPECT_EQ(off.alarms, 0);
  EXPECT_EQ(on.alarms, 1);
  EXPECT_GE(on.first_alarm_us, 8'000'000);  // a window's worth of fixes
  EXPECT_LT(on.first_alarm_us, 12'000'000);
  EXPECT_EQ(on.alarm_reason.rfind("integrity: ", 0), 0U) << on.alarm_reason;
  EXPECT_LT(on.end_error_m, 0.5);
  EXPECT_TRUE(on.converged_at_end);

  // The map right, the GNSS off: no alarm, the map keeps the estimate.
  for (const auto& [off_m, for_s] : {std::pair{10.0, 5.0}, std::pair{10.0, 25.0}}) {
    const LockRun multipath = RunWrongLock(10.0, 0.0, off_m, for_s);
    EXPECT_EQ(multipath.alarms, 0) << off_m << " m for " << for_s << " s";
    EXPECT_LT(multipath.end_error_m, 0.5);
  }
  // 20 m for 15 s from 10 s on (a jump, beyond what multipath does here), on a lock the GNSS
  // had agreed with: the GNSS is outvoted, no alarm, the map keeps the estimate.
  const LockRun jump = RunWrongLock(10.0, 0.0, 20.0, 15.0);
  EXPECT_EQ(jump.alarms, 0);
  EXPECT_GE(jump.gnss_distrusted, 1);
  EXPECT_LT(jump.end_error_m, 0.5);
}

// The GNSS as a second witness of a map jump. The matcher's poses are right but for a spell
// when it takes a parallel road 7 m north with a confident covariance (road edges fit any
// parallel edge): three such poses over a second are a persistent jump, which the filter takes
// when nothing contradicts it. The truthful GNSS lies nearer the estimate: the jump is refused
// and counted, the estimate stays on the truth. A filter that starts 7 m off (a first fix from
// multipath) still jumps onto the true walls: there the GNSS is nearer the jump.
struct JumpRun {
  double max_error_m = 0.0;  // after the first 5 s
  double end_error_m = 0.0;
  int64_t refused = 0;
  int64_t jumps = 0;
};
JumpRun RunMapJump(double window_s, double start_off_m, double wrong_off_m) {
  RobotEkf::Options o = OptionsFor(Scenario{});
  o.integrity_window_s = window_s;
  OffStart start = StartOff(o, 37, start_off_m);
  const SimRun& run = start.run;
  RobotEkf* ekf = start.ekf.get();
  std::size_t ti = 0;
  int64_t next_map_us = 500'000;
  JumpRun out;
  for (Input in : run.inputs) {
    Deliver(*ekf, in);
    const auto* imu = std::get_if<ImuSample>(&in.sample);
    if (imu == nullptr) continue;
    while (ti + 1 < run.truth.size() && run.truth[ti].t_us < imu->t_us) ++ti;
    if (run.truth[ti].t_us != imu->t_us) continue;
    const Vector6& x = run.truth[ti].x;
    const EkfEstimate e = ekf->Latest();
    if (imu->t_us >= 5'000'000) {
      out.max_error_m = std::max(out.max_error_m, std::hypot(e.x_m - x(0), e.y_m - x(1)));
    }
    if (imu->t_us < next_map_us) continue;
    next_map_us += 500'000;
    const bool wrong = imu->t_us >= 15'000'000 && imu->t_us < 25'000'000;
    MapPoseSample m;
    m.t_us = run.truth[ti].t_us;
    m.x_m = x(0);
    m.y_m = x(1) + (wrong ? wrong_off_m : 0.0);
    m.yaw_rad = x(2);
    m.covariance = Eigen::Vector3d(0.05 * 0.05, 0.05 * 0.05, 0.01 * 0.01).asDiagonal();
    ekf->AddMapPose(m);
  }
  const EkfEstimate e = ekf->Latest();
  out.end_error_m = std::hypot(e.x_m - run.truth.back().x(0), e.y_m - run.truth.back().x(1));
  const EkfHealth h = ekf->Health();
  out.refused = h.map_jumps_refused;
  out.jumps = h.sources[static_cast<size_t>(EkfSource::kMapMatch)].counters.jump_reaccepted;
  return out;
}

TEST(RobotEkf, AMapJumpTheGnssContradictsIsRefused) {
  const JumpRun blind = RunMapJump(0.0, 0.0, 7.0);  // no window of fixes: the map's word alone
  const JumpRun witnessed = RunMapJump(10.0, 0.0, 7.0);
  std::printf("[ witness ] a 7 m jump to a parallel road: max error %.2f m without the GNSS "
              "witness (%lld jumps), %.2f m with it (%lld refused)\n",
              blind.max_error_m, static_cast<long long>(blind.jumps), witnessed.max_error_m,
              static_cast<long long>(witnessed.refused));
  EXPECT_GT(blind.max_error_m, 5.0);
  EXPECT_GE(blind.jumps, 1);
  EXPECT_EQ(blind.refused, 0);
  EXPECT_LT(witnessed.max_error_m, 0.5);
  EXPECT_GE(witnessed.refused, 1);
  EXPECT_EQ(witnessed.jumps, 0);
  EXPECT_LT(witnessed.end_error_m, 0.5);

  // Wrong from the start, the matcher right: the GNSS is nearer the jump, which is taken.
  const JumpRun recover = RunMapJump(10.0, 7.0, 0.0);
  EXPECT_GE(recover.jumps, 1);
  EXPECT_EQ(recover.refused, 0);
  EXPECT_LT(recover.end_error_m, 0.5);
}

TEST(RobotEkf, BadMapPosesAreRejectedAndCounted) {
  auto ekf = MakeEkf(OptionsFor(Scenario{}));
  MapPoseSample m;
  m.t_us = 1000;
  m.x_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(ekf->AddMapPose(m));
  m.x_m = 0.0;
  m.covariance << 1, 0.5, 0, 0, 1, 0, 0, 0, 1;  // not symmetric
  EXPECT_FALSE(ekf->AddMapPose(m));
  m.covariance = -Eigen::Matrix3d::Identity();  // not positive definite
  EXPECT_FALSE(ekf->AddMapPose(m));
  const auto c = ekf->Health().sources[static_cast<size_t>(EkfSource::kMapMatch)].counters;
  EXPECT_EQ(c.rejected_quality, 3);
  EXPECT_STREQ(EkfSourceName(EkfSource::kMapMatch), "map_match");
}

// A start beside a building: every fix fails the quality gate (HDOP 8), so the filter has no
// position until it is told where the robot stands. The told pose replaces the position with
// its own uncertainty; map matches then pin it down. Told again elsewhere, it moves there.
TEST(RobotEkf, APosePriorGivesAPositionThatMapMatchesThenPinDown) {
  RobotEkf::Options o = OptionsFor(Scenario{});
  auto ekf = MakeEkf(o);
  GnssSample weak;
  weak.fix_quality = 1;
  weak.satellites = 6;
  weak.hdop = 8.0;
  weak.lat_deg = kLat0 + 1e-4;
  weak.lon_deg = kLon0;
  for (int64_t t = 0; t <= 2'000'000; t += 200'000) {
    weak.t_us = t;
    ekf->AddGnss(weak);
    ekf->AddSpeed({t, 0.0, 0.01 * 0.01});
  }
  EXPECT_FALSE(ekf->Latest().position_initialised);

  PosePriorSample prior;
  prior.t_us = 2'100'000;
  prior.x_m = 10.0;
  prior.y_m = 5.0;
  prior.position_stddev_m = 4.0;
  prior.has_yaw = true;
  prior.yaw_rad = 0.5;
  prior.yaw_stddev_rad = 0.3;
  ASSERT_TRUE(ekf->AddPosePrior(prior));
  EkfEstimate e = ekf->Estimate(2'100'000);
  EXPECT_TRUE(e.position_initialised);
  EXPECT_TRUE(e.heading_initialised);
  EXPECT_NEAR(e.x_m, 10.0, 1e-9);
  EXPECT_NEAR(e.y_m, 5.0, 1e-9);
  EXPECT_NEAR(std::sqrt(e.covariance(0, 0)), 4.0, 1e-6);
  EXPECT_NEAR(e.covariance(0, 1), 0.0, 1e-12);
  EXPECT_NEAR(std::sqrt(e.covariance(2, 2)), 0.3, 1e-6);

  // The walls say (12, 6), yaw 0.45, 2.2 m and 0.05 rad from the told pose: within its
  // uncertainty, so fused, not gated.
  MapPoseSample m;
  m.x_m = 12.0;
  m.y_m = 6.0;
  m.yaw_rad = 0.45;
  m.covariance = Eigen::Vector3d(0.05 * 0.05, 0.05 * 0.05, 0.01 * 0.01).asDiagonal();
  for (int64_t t = 2'200'000; t <= 5'000'000; t += 500'000) {
    m.t_us = t;
    EXPECT_TRUE(ekf->AddMapPose(m)) << t;
    ekf->AddSpeed({t, 0.0, 0.01 * 0.01});
  }
  e = ekf->Estimate(5'000'000);
  EXPECT_NEAR(e.x_m, 12.0, 0.05);
  EXPECT_NEAR(e.y_m, 6.0, 0.05);
  EXPECT_LT(std::sqrt(e.covariance(0, 0)), 0.1);
  EXPECT_EQ(ekf->Health().sources[static_cast<size_t>(EkfSource::kPosePrior)].counters.accepted, 1);

  // Told it stands 30 m away (the operator carried it): it is there, as unsure as it was told.
  prior.t_us = 5'100'000;
  prior.x_m = 40.0;
  prior.has_yaw = false;
  ASSERT_TRUE(ekf->AddPosePrior(prior));
  e = ekf->Estimate(5'100'000);
  EXPECT_NEAR(e.x_m, 40.0, 1e-9);
  EXPECT_NEAR(std::sqrt(e.covariance(0, 0)), 4.0, 1e-6);
  EXPECT_NEAR(e.yaw_rad, 0.45, 0.02);  // the heading stays the filter's

  // Nonsense is counted, never fused.
  PosePriorSample bad = prior;
  bad.x_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(ekf->AddPosePrior(bad));
  bad = prior;
  bad.position_stddev_m = 0.0;
  EXPECT_FALSE(ekf->AddPosePrior(bad));
  bad = prior;
  bad.has_yaw = true;
  bad.yaw_stddev_rad = -1.0;
  EXPECT_FALSE(ekf->AddPosePrior(bad));
  EXPECT_EQ(
      ekf->Health().sources[static_cast<size_t>(EkfSource::kPosePrior)].counters.rejected_quality,
      3);
  EXPECT_STREQ(EkfSourceName(EkfSource::kPosePrior), "pose_prior");
}

TEST(RobotEkf, HeadingIsInitialisedFromGnssCourseOnceMoving) {
  Scenario sc;
  sc.duration_s = 20.0;
  sc.start_still = true;
  sc.relative = false;
  auto conv = MakeEkf(OptionsFor(sc));
  SimRun run = Simulate(sc, *conv, 15);
  auto ekf = MakeEkf(OptionsFor(sc));  // No Reset: position and heading unknown.
  bool heading_seen_while_still = false;
  int64_t init_t = 0;
  for (const Input& in : run.inputs) {
    Deliver(*ekf, in);
    const EkfHealth h = ekf->Health();
    if (h.heading_initialised && in.arrival_us < 3000000) heading_seen_while_still = true;
    if (h.heading_initialised && init_t == 0) init_t = in.arrival_us;
    if (in.arrival_us == 2000000) {
      EXPECT_TRUE(h.position_initialised);
      EXPECT_FALSE(h.converged);
      EXPECT_NE(h.reason.find("no heading yet"), std::string::npos) << h.reason;
    }
  }
  EXPECT_FALSE(heading_seen_while_still);
  // 5 m baseline at 1.5 m/s: about 3.3 s after the start of motion (GNSS noise 1 m; a restart
  // when bearing and course disagree adds a few seconds).
  EXPECT_GT(init_t, 3000000 + 2000000);
  EXPECT_LT(init_t, 3000000 + 9000000);
  const EkfHealth h = ekf->Health();
  EXPECT_TRUE(h.converged) << h.reason;
  const EkfEstimate e = ekf->Latest();
  EXPECT_LT(std::abs(Wrap(e.yaw_rad - run.truth.back().x(2))), 0.1);
}

TEST(RobotEkf, HeadingFromCourseWhileReversingFacesTheOtherWay) {
  // The robot faces east (yaw 0) and reverses west at 1.5 m/s: the GNSS course says west.
  Scenario sc;
  auto ekf = MakeEkf(OptionsFor(sc));
  for (int k = 1; k <= 800; ++k) {
    const int64_t t = k * 10000;
    ImuSample imu;
    imu.t_us = t;
    ekf->AddImu(imu);
    if (k % 5 == 0) {
      SpeedSample sp;
      sp.t_us = t;
      sp.speed_mps = -1.5;
      sp.variance_m2ps2 = 0.01;
      ekf->AddSpeed(sp);
    }
    if (k % 20 == 10) {
      GnssSample g;
      g.t_us = t;
      EnuToGeodetic(*ekf, {-1.5 * static_cast<double>(t) * 1e-6, 0.0}, g.lat_deg, g.lon_deg);
      g.fix_quality = 1;
      g.satellites = 9;
      g.hdop = 1.0;
      g.position_stddev_m = 0.5;
      g.has_velocity = true;
      g.speed_mps = 1.5;
      g.course_rad = 1.5 * kPi;  // West.
      ekf->AddGnss(g);
    }
  }
  const EkfEstimate e = ekf->Latest();
  ASSERT_TRUE(e.heading_initialised);
  EXPECT_LT(std::abs(Wrap(e.yaw_rad - 0.0)), 0.1) << e.yaw_rad;
  EXPECT_NEAR(e.speed_mps, -1.5, 0.1);
  EXPECT_NEAR(e.x_m, -12.0, 1.0);
}

TEST(RobotEkf, MagnetometerOnlyWhenItPassesItsChecks) {
  Scenario sc;
  RobotEkf::Options o = OptionsFor(sc);
  o.use_magnetometer = true;
  o.mag_declination_rad = 0.05;
  auto ekf = MakeEkf(o);
  Vector6 x = Vector6::Zero();
  x(2) = 0.3;
  Matrix6 p = Matrix6::Identity() * 1e-4;
  p(2, 2) = 0.04;
  ASSERT_TRUE(ekf->Reset(0, x, p));
  // A field of the expected norm and inclination for yaw = 0.35.
  auto field = [&](double yaw, double norm, double incl) {
    const double angle = kPi / 2 - o.mag_declination_rad - yaw;  // Field direction in base_link.
    ImuSample s;
    s.has_mag = true;
    s.mag_x_ut = norm * std::cos(incl) * std::cos(angle);
    s.mag_y_ut = norm * std::cos(incl) * std::sin(angle);
    s.mag_z_ut = -norm * std::sin(incl);
    return s;
  };
  int64_t t = 10000;
  auto send = [&](ImuSample s) {
    s.t_us = t;
    t += 10000;
    ekf->AddImu(s);
  };
  send(field(0.35, 48.0, 1.13));
  send(field(0.35, 80.0, 1.13));  // Norm off (a motor's field).
  send(field(0.35, 48.0, 0.6));   // Inclination off.
  send(field(2.0, 48.0, 1.13));   // Disagrees with the filter by 1.7 rad.
  const auto c = ekf->Health().sources[static_cast<size_t>(EkfSource::kMagnetometer)].counters;
  EXPECT_EQ(c.accepted, 1);
  EXPECT_EQ(c.rejected_quality, 3);
  const EkfEstimate e = ekf->Latest();
  EXPECT_GT(e.yaw_rad, 0.3);  // Pulled towards 0.35.
  EXPECT_LT(e.yaw_rad, 0.35);
}

TEST(RobotEkf, ConsistentNeesOverMonteCarloRuns) {
  Scenario sc;
  sc.duration_s = 20.0;
  constexpr int kRuns = 25;
  auto conv = MakeEkf(OptionsFor(sc));
  // NEES of (x, y, yaw) at each second, summed over the runs.
  std::vector<double> nees_sum;
  double total = 0.0;
  int count = 0;
  for (int r = 0; r < kRuns; ++r) {
    SimRun run = Simulate(sc, *conv, 100 + static_cast<uint32_t>(r));
    auto ekf = MakeEkf(OptionsFor(sc));
    ASSERT_TRUE(ekf->Reset(0, run.x0_est, run.p0));
    size_t truth_i = 0;
    int sample = 0;
    for (const Input& in : run.inputs) {
      Deliver(*ekf, in);
      if (!std::holds_alternative<ImuSample>(in.sample)) continue;
      const Truth& tr = run.truth[truth_i++];
      if (tr.t_us % 1000000 != 0) continue;
      const EkfEstimate e = ekf->Estimate(tr.t_us);
      const Eigen::Vector3d err(e.x_m - tr.x(0), e.y_m - tr.x(1), Wrap(e.yaw_rad - tr.x(2)));
      const Eigen::Matrix3d p = e.covariance.topLeftCorner<3, 3>();
      const double nees = err.dot(p.ldlt().solve(err));
      if (static_cast<size_t>(sample) >= nees_sum.size()) nees_sum.push_back(0.0);
      nees_sum[static_cast<size_t>(sample++)] += nees;
      total += nees;
      ++count;
    }
  }
  // Average NEES of 3 dof over 25 runs: 75 dof / 25; two-sided 95 % bounds [2.23, 3.91].
  const double lo = 2.23, hi = 3.91;
  int inside = 0;
  for (double s : nees_sum) inside += (s / kRuns >= lo && s / kRuns <= hi) ? 1 : 0;
  const double mean = total / count;
  std::printf("NEES(x, y, yaw) mean %.3f over %d samples; %d of %zu epochs inside [%.2f, %.2f]\n",
              mean, count, inside, nees_sum.size(), lo, hi);
  EXPECT_GT(mean, 2.5) << "underconfident: covariance too large";
  EXPECT_LT(mean, 3.5) << "overconfident: covariance too small";
  EXPECT_GE(inside, static_cast<int>(0.8 * static_cast<double>(nees_sum.size())))
      << inside << " of " << nees_sum.size() << " mean " << mean;
}

TEST(RobotEkf, BadInputsAreCountedNotFatal) {
  Scenario sc;
  auto ekf = MakeEkf(OptionsFor(sc));
  ASSERT_TRUE(ekf->Reset(0, Vector6::Zero(), Matrix6::Identity()));
  ImuSample imu;
  imu.t_us = 10000;
  imu.gyro_z_radps = std::nan("");
  EXPECT_FALSE(ekf->AddImu(imu));
  RelativePoseSample r;
  r.t0_us = 20000;
  r.t1_us = 10000;  // Backwards interval.
  EXPECT_FALSE(ekf->AddRelativePose(r));
  r.t0_us = 0;
  r.covariance(0, 0) = -1.0;
  EXPECT_FALSE(ekf->AddRelativePose(r, EkfSource::kVisualOdometry));
  SpeedSample s;
  s.t_us = 10000;
  s.variance_m2ps2 = 0.0;
  EXPECT_FALSE(ekf->AddSpeed(s));
  Matrix6 not_psd = Matrix6::Identity();
  not_psd(0, 0) = -1.0;
  EXPECT_FALSE(ekf->Reset(0, Vector6::Zero(), not_psd));
  const EkfHealth h = ekf->Health();
  EXPECT_EQ(h.sources[0].counters.rejected_quality, 1);
  EXPECT_EQ(h.sources[static_cast<size_t>(EkfSource::kRelativePose)].counters.rejected_quality, 1);
  EXPECT_EQ(h.sources[static_cast<size_t>(EkfSource::kVisualOdometry)].counters.rejected_quality,
            1);
  EXPECT_EQ(h.sources[static_cast<size_t>(EkfSource::kSpeed)].counters.rejected_quality, 1);
  EXPECT_FALSE(ekf->Estimate(-5).valid);  // Before the history.
}

}  // namespace
}  // namespace autopilot::estimation
