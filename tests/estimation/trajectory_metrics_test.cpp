// ATE / RPE against hand-computed answers on synthetic trajectories.

#include "autopilot/estimation/trajectory_metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace autopilot::estimation {
namespace {

// A circle of radius 10 m at 1 m/s, sampled every `dt_s`, from t = 0 to 60 s.
std::vector<PoseSample> Circle(double dt_s, double dx_m = 0.0, double dyaw_rad = 0.0) {
  std::vector<PoseSample> out;
  for (double t = 0.0; t <= 60.0 + 1e-9; t += dt_s) {
    const double a = t / 10.0;
    out.push_back({core::FromSeconds(t), 10.0 * std::sin(a) + dx_m, 10.0 - 10.0 * std::cos(a),
                   std::remainder(a + dyaw_rad, 2.0 * M_PI), true});
  }
  return out;
}

TEST(TrajectoryMetricsTest, PerfectEstimateHasZeroError) {
  const auto truth = Circle(0.1);
  const auto m = CompareTrajectories(Circle(0.02), truth, {});
  EXPECT_EQ(m.ate_m.count, static_cast<std::int64_t>(truth.size()));
  EXPECT_LT(m.ate_m.max, 1e-3);  // linear interpolation of a 1 m/s circle at 50 Hz
  EXPECT_LT(m.rpe_trans_m.max, 1e-3);
  EXPECT_LT(m.rpe_yaw_rad.max, 1e-9);
}

TEST(TrajectoryMetricsTest, ConstantOffsetIsAbsoluteNotRelativeError) {
  const auto truth = Circle(0.1);
  const auto m = CompareTrajectories(Circle(0.1, 0.5), truth, {});
  EXPECT_NEAR(m.ate_m.rmse, 0.5, 1e-9);
  EXPECT_NEAR(m.ate_m.p50, 0.5, 1e-9);
  EXPECT_LT(m.rpe_trans_m.max, 1e-9);  // the same motion, shifted
}

TEST(TrajectoryMetricsTest, HeadingOffsetShowsInRelativeTranslation) {
  // A yaw error of 0.1 rad rotates the 1 m motion of each second: |2 sin(0.05)| m of RPE.
  const auto truth = Circle(0.1);
  const auto m = CompareTrajectories(Circle(0.1, 0.0, 0.1), truth, {});
  EXPECT_NEAR(m.ate_yaw_rad.rmse, 0.1, 1e-9);
  EXPECT_LT(m.ate_m.max, 1e-9);
  const double chord = 2.0 * 10.0 * std::sin(0.05);  // 1 s of the 10 m circle
  EXPECT_NEAR(m.rpe_trans_m.p50, 2.0 * std::sin(0.05) * chord, 1e-6);
  EXPECT_LT(m.rpe_yaw_rad.max, 1e-9);
}

TEST(TrajectoryMetricsTest, InvalidAndMissingEstimatesAreCountedNotScored) {
  const auto truth = Circle(0.1);
  auto estimate = Circle(0.1, 3.0);
  for (auto& p : estimate) p.valid = p.t_us >= core::FromSeconds(30.0);
  // No estimate in (50, 55): a gap longer than max_gap_s is not interpolated across.
  std::erase_if(estimate, [](const PoseSample& p) {
    return p.t_us > core::FromSeconds(50.0) && p.t_us < core::FromSeconds(55.0);
  });
  const auto m = CompareTrajectories(estimate, truth, {});
  EXPECT_EQ(m.invalid_estimates, 300);  // t = 0.0 .. 29.9
  EXPECT_EQ(m.ate_m.count, static_cast<std::int64_t>(truth.size()) - 300 - 49);
  EXPECT_NEAR(m.ate_m.max, 3.0, 1e-9);
}

TEST(TrajectoryMetricsTest, WindowAndEmptyInputs) {
  const auto truth = Circle(0.1);
  TrajectoryMetricsOptions o;
  o.from_s = 10.0;
  o.to_s = 20.0;
  EXPECT_EQ(CompareTrajectories(Circle(0.1), truth, o).ate_m.count, 101);
  const auto none = CompareTrajectories({}, truth, {});
  EXPECT_EQ(none.ate_m.count, 0);
  EXPECT_TRUE(std::isnan(none.ate_m.rmse));
}

TEST(TrajectoryMetricsTest, FixErrorsAgainstTruth) {
  const auto truth = Circle(0.1);
  std::vector<PoseSample> fixes;
  for (const auto& p : Circle(0.2)) fixes.push_back({p.t_us, p.x_m + 3.0, p.y_m + 4.0, 0.0, true});
  fixes.push_back({core::FromSeconds(5.0), 0.0, 0.0, 0.0, false});  // no fix: not scored
  const ErrorStats s = CompareFixes(fixes, truth, {});
  EXPECT_EQ(s.count, 301);
  EXPECT_NEAR(s.rmse, 5.0, 1e-9);
}

TEST(TrajectoryMetricsTest, MissingLogIsAnError) {
  EXPECT_FALSE(ReadLoggedTrajectories("/nonexistent/x.lcm").ok());
}

}  // namespace
}  // namespace autopilot::estimation
