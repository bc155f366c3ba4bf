// Replay of a real MRPT rawlog (SENA Telecom faculty, Univ. Malaga, one loop: 2D laser scans
// and wheel odometry) through LidarOdometry and RobotEkf. The log's odometry stands in for the
// IMU (its yaw rate as the gyro) and the wheel speed; ICP relative poses are fused as measured.
// MRPT is used here only to read the log.

#include <gtest/gtest.h>
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/obs/CRawlog.h>
#include <mrpt/obs/CSensoryFrame.h>
#include <mrpt/poses/CPose2D.h>
#include <mrpt/system/datetime.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/estimation/lidar_odometry.hpp"
#include "autopilot/estimation/robot_ekf.hpp"

namespace autopilot::estimation {
namespace {

constexpr double kPi = std::numbers::pi;

std::string FindLog() {
  const std::string committed =
      std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/mrpt_sena/sena_telecom_one_loop.rawlog";
  if (std::filesystem::exists(committed)) return committed;
  const std::string shared = std::string(AUTOPILOT_SOURCE_DIR) +
                             "/../shared/data/mrpt/"
                             "2006-01ENE-21-SENA_Telecom_Faculty_one_loop_only.rawlog";
  if (std::filesystem::exists(shared)) return shared;
  return {};
}

struct Step {
  double t_s = 0.0;
  mrpt::poses::CPose2D odometry_increment;  // Since the previous step, in the previous frame.
  std::vector<Eigen::Vector2d> points;      // base_link.
};

std::vector<Step> LoadSteps(const std::string& path) {
  mrpt::obs::CRawlog log;
  std::vector<Step> steps;
  if (!log.loadFromRawLogFile(path)) return steps;
  mrpt::poses::CPose2D pending_odo;
  for (size_t i = 0; i < log.size(); ++i) {
    if (log.getType(i) == mrpt::obs::CRawlog::etActionCollection) {
      const auto actions = log.getAsAction(i);
      if (!actions) continue;
      const auto move = actions->getBestMovementEstimation();
      if (move && move->poseChange) pending_odo = pending_odo + move->poseChange->getMeanVal();
    } else if (log.getType(i) == mrpt::obs::CRawlog::etSensoryFrame) {
      const auto sf = log.getAsObservations(i);
      if (!sf) continue;
      const auto scan = sf->getObservationByClass<mrpt::obs::CObservation2DRangeScan>();
      if (!scan) continue;
      Step s;
      s.t_s = mrpt::Clock::toDouble(scan->timestamp);
      s.odometry_increment = pending_odo;
      pending_odo = mrpt::poses::CPose2D();
      const size_t n = scan->getScanSize();
      const double da = n > 1 ? scan->aperture / static_cast<double>(n - 1) : 0.0;
      const mrpt::poses::CPose2D sensor(scan->sensorPose);
      for (size_t k = 0; k < n; ++k) {
        if (!scan->getScanRangeValidity(k)) continue;
        const double r = scan->getScanRange(k);
        const double a = (scan->rightToLeft ? 1.0 : -1.0) *
                         (-0.5 * scan->aperture + da * static_cast<double>(k));
        const mrpt::poses::CPose2D p =
            sensor + mrpt::poses::CPose2D(r * std::cos(a), r * std::sin(a), 0.0);
        s.points.emplace_back(p.x(), p.y());
      }
      steps.push_back(std::move(s));
    }
  }
  return steps;
}

TEST(RawlogReplay, SenaLoopThroughLidarOdometryAndEkf) {
  const std::string path = FindLog();
  if (path.empty()) GTEST_SKIP() << "no SENA rawlog in tests/data/mrpt_sena or ../shared/data/mrpt";
  const std::vector<Step> steps = LoadSteps(path);
  ASSERT_GE(steps.size(), 200u) << path;

  auto lo_made = LidarOdometry::Create(LidarOdometry::Options{});
  ASSERT_TRUE(lo_made.ok());
  LidarOdometry& lo = **lo_made;
  RobotEkf::Options eo;
  eo.use_magnetometer = false;
  // Wheel odometry as the "gyro": far noisier than a MEMS gyro (slip, 2006 Pioneer encoders).
  eo.gyro_stddev_radps = 0.05;
  eo.gyro_bias_walk_radps_per_sqrt_s = 0.005;
  auto ekf_made = RobotEkf::Create(eo);
  ASSERT_TRUE(ekf_made.ok());
  RobotEkf& ekf = **ekf_made;

  const double t0 = steps.front().t_s;
  auto us = [&](double t) { return static_cast<int64_t>(std::llround((t - t0) * 1e6)); };
  ASSERT_TRUE(ekf.Reset(0, RobotEkf::Vector6::Zero(), RobotEkf::Matrix6::Identity() * 1e-4));

  Pose2d icp_path, odo_path;  // Integrated ICP increments / integrated odometry.
  double icp_length = 0.0, odo_length = 0.0;
  int valid = 0, degenerate = 0;
  // Per matched scan: t_s, ICP increment (dx_m, dy_m, dyaw_rad), EKF pose after fusing it.
  std::string trace = "t_s,icp_dx_m,icp_dy_m,icp_dyaw_rad,ekf_x_m,ekf_y_m,ekf_yaw_rad\n";
  for (size_t i = 0; i < steps.size(); ++i) {
    const Step& s = steps[i];
    const mrpt::poses::CPose2D& d = s.odometry_increment;
    if (i > 0) {
      const double dt = s.t_s - steps[i - 1].t_s;
      ASSERT_GT(dt, 0.0);
      // Odometry as the 100 Hz gyro and as wheel speed over the interval.
      const double rate = d.phi() / dt;
      const double speed = std::hypot(d.x(), d.y()) / dt * (d.x() < 0 ? -1.0 : 1.0);
      const int64_t a = us(steps[i - 1].t_s), b = us(s.t_s);
      for (int64_t t = a + 10000; t <= b; t += 10000) {
        ImuSample imu;
        imu.t_us = t;
        imu.gyro_z_radps = rate;
        ekf.AddImu(imu);
      }
      SpeedSample sp;
      sp.t_us = b;
      sp.speed_mps = speed;
      sp.variance_m2ps2 = 0.05 * 0.05 + 0.01 * speed * speed;
      ekf.AddSpeed(sp);
      const double c = std::cos(odo_path.yaw_rad), sn = std::sin(odo_path.yaw_rad);
      odo_path = {odo_path.x_m + c * d.x() - sn * d.y(), odo_path.y_m + sn * d.x() + c * d.y(),
                  std::remainder(odo_path.yaw_rad + d.phi(), 2 * kPi)};
      odo_length += std::hypot(d.x(), d.y());
    }
    LidarScan scan;
    scan.t_us = us(s.t_s);
    for (const Eigen::Vector2d& p : s.points) scan.points.push_back({p.x(), p.y(), scan.t_us});
    const EkfEstimate e = ekf.Estimate(scan.t_us);
    const LidarOdometryResult r = lo.Process(scan, {e.valid, e.speed_mps, e.yaw_rate_radps});
    if (!r.valid) continue;
    ++valid;
    degenerate += r.degenerate ? 1 : 0;
    ekf.AddRelativePose(r.increment);
    const EkfEstimate now = ekf.Latest();
    char row[160];
    std::snprintf(row, sizeof(row), "%.6f,%.4f,%.4f,%.5f,%.4f,%.4f,%.5f\n",
                  static_cast<double>(scan.t_us) * 1e-6, r.increment.dx_m, r.increment.dy_m,
                  r.increment.dyaw_rad, now.x_m, now.y_m, now.yaw_rad);
    trace += row;
    const double c = std::cos(icp_path.yaw_rad), sn = std::sin(icp_path.yaw_rad);
    icp_path = {icp_path.x_m + c * r.increment.dx_m - sn * r.increment.dy_m,
                icp_path.y_m + sn * r.increment.dx_m + c * r.increment.dy_m,
                std::remainder(icp_path.yaw_rad + r.increment.dyaw_rad, 2 * kPi)};
    icp_length += std::hypot(r.increment.dx_m, r.increment.dy_m);
  }
  const EkfEstimate last = ekf.Latest();
  const EkfHealth h = ekf.Health();
  const auto& rel = h.sources[static_cast<size_t>(EkfSource::kRelativePose)].counters;
  const auto& spd = h.sources[static_cast<size_t>(EkfSource::kSpeed)].counters;
  std::printf(
      "sena: %zu scans over %.1f s; icp valid %d (degenerate %d); path length icp %.2f m odo "
      "%.2f m\n  end: odo (%.2f, %.2f, %.3f) icp (%.2f, %.2f, %.3f) ekf (%.2f, %.2f, %.3f) "
      "ekf pos sd %.2f m\n  ekf relative accepted %lld gated %lld; speed accepted %lld gated "
      "%lld\n",
      steps.size(), steps.back().t_s - t0, valid, degenerate, icp_length, odo_length, odo_path.x_m,
      odo_path.y_m, odo_path.yaw_rad, icp_path.x_m, icp_path.y_m, icp_path.yaw_rad, last.x_m,
      last.y_m, last.yaw_rad, h.position_stddev_m, static_cast<long long>(rel.accepted),
      static_cast<long long>(rel.gated), static_cast<long long>(spd.accepted),
      static_cast<long long>(spd.gated));

  // Figures this log offers (see README): every scan after the first matches.
  EXPECT_GE(valid, static_cast<int>(steps.size()) - 3);
  // ICP and odometry agree on the distance travelled within 5 %.
  EXPECT_NEAR(icp_length / odo_length, 1.0, 0.05);
  // No divergence: the EKF (no absolute source here) ends finite and between the two dead
  // reckonings it fuses: within 3 m / 0.3 rad of the integrated ICP path (measured 1.7 m,
  // 0.20 rad; odometry and ICP themselves end 10.7 m / 0.40 rad apart after 76 m).
  EXPECT_TRUE(last.covariance.allFinite());
  EXPECT_LT(std::hypot(last.x_m - icp_path.x_m, last.y_m - icp_path.y_m), 3.0);
  EXPECT_LT(std::abs(std::remainder(last.yaw_rad - icp_path.yaw_rad, 2 * kPi)), 0.3);
  EXPECT_GE(rel.accepted, static_cast<int64_t>(0.85 * valid));  // Measured 201 of 224.
  EXPECT_EQ(h.internal_errors, 0);

  // Behaviour changes show as a diff of the committed trace (AUTOPILOT_UPDATE_EXPECTED=1
  // rewrites it; review the diff like code).
  const std::string expected_path =
      std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/mrpt_sena/expected_trace.csv";
  if (std::getenv("AUTOPILOT_UPDATE_EXPECTED") != nullptr) {
    std::ofstream(expected_path) << trace;
    GTEST_SKIP() << "rewrote " << expected_path;
  }
  std::ifstream in(expected_path);
  ASSERT_TRUE(in) << "missing " << expected_path;
  std::stringstream expected;
  expected << in.rdbuf();
  std::istringstream got_lines(trace), want_lines(expected.str());
  std::string got, want;
  int line = 0, worst_line = 0;
  double worst = 0.0;
  while (std::getline(want_lines, want)) {
    ASSERT_TRUE(std::getline(got_lines, got)) << "trace shorter than expected at line " << line;
    if (line++ == 0) continue;
    std::istringstream a(got), b(want);
    std::string fa, fb;
    while (std::getline(a, fa, ',') && std::getline(b, fb, ',')) {
      const double d = std::abs(std::stod(fa) - std::stod(fb));
      if (d > worst) {
        worst = d;
        worst_line = line;
      }
    }
  }
  EXPECT_FALSE(std::getline(got_lines, got)) << "trace longer than expected";
  // Printed with 4-5 decimals; 2e-3 allows for floating-point differences between builds.
  EXPECT_LT(worst, 2e-3) << "largest difference at line " << worst_line << " of " << expected_path;
}

}  // namespace
}  // namespace autopilot::estimation
