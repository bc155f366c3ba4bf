#include "autopilot/estimation/odom_frame.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace autopilot::estimation {
namespace {

constexpr std::int64_t kStepUs = 10'000;  // the EKF's 100 Hz

TEST(OdomFrameTest, StraightLineAtConstantSpeed) {
  OdomFrame f;
  for (int i = 0; i <= 500; ++i) f.Update(i * kStepUs, 0.8, 0.0);
  EXPECT_NEAR(f.pose().x_m, 4.0, 1e-9);  // 5 s at 0.8 m/s
  EXPECT_NEAR(f.pose().y_m, 0.0, 1e-12);
  EXPECT_NEAR(f.pose().yaw_rad, 0.0, 1e-12);
}

TEST(OdomFrameTest, ConstantTurnTracesTheExactCircle) {
  // 0.8 m/s at 0.25 rad/s: a 3.2 m radius circle about (0, 3.2); every point on it.
  OdomFrame f;
  const double v = 0.8, w = 0.25, r = v / w;
  double worst = 0.0;
  for (int i = 0; i <= 2600; ++i) {  // 26 s: more than one turn (25.1 s)
    const OdomPose& p = f.Update(i * kStepUs, v, w);
    worst = std::max(worst, std::abs(std::hypot(p.x_m, p.y_m - r) - r));
  }
  EXPECT_LT(worst, 1e-9);
  const double t = 26.0;
  EXPECT_NEAR(f.pose().x_m, r * std::sin(w * t), 1e-8);
  EXPECT_NEAR(f.pose().y_m, r * (1.0 - std::cos(w * t)), 1e-8);
  EXPECT_NEAR(f.pose().yaw_rad, std::remainder(w * t, 2.0 * M_PI), 1e-9);
}

TEST(OdomFrameTest, StaleNonFiniteAndStalledSamplesMoveNothing) {
  OdomFrame f(0.5);
  f.Update(0, 1.0, 0.0);
  f.Update(kStepUs, 1.0, 0.0);
  const OdomPose before = f.pose();
  f.Update(kStepUs, 1.0, 0.0);                                         // not newer
  f.Update(kStepUs / 2, 1.0, 0.0);                                     // older
  f.Update(2 * kStepUs, std::numeric_limits<double>::quiet_NaN(), 0);  // non-finite
  f.Update(2 * kStepUs + 1'000'000, 1.0, 0.0);                         // a 1 s gap
  EXPECT_EQ(f.pose().x_m, before.x_m);
  EXPECT_EQ(f.skipped(), 4);
  f.Update(2 * kStepUs + 1'010'000, 1.0, 0.0);  // resumes from the gap's end
  EXPECT_NEAR(f.pose().x_m, before.x_m + 0.01, 1e-12);
}

TEST(OdomFrameTest, TransferPointMapsThroughTheRigidTransform) {
  // The robot at (10, 5) facing north in the map is at (1, 2) facing east in odom: a map point
  // 3 m north of it is 3 m east of it in odom.
  const OdomPose map{10.0, 5.0, M_PI / 2};
  const OdomPose odom{1.0, 2.0, 0.0};
  const Point2 p = TransferPoint(map, odom, {10.0, 8.0});
  EXPECT_NEAR(p.x_m, 4.0, 1e-12);
  EXPECT_NEAR(p.y_m, 2.0, 1e-12);
  const Point2 self = TransferPoint(map, odom, {10.0, 5.0});
  EXPECT_NEAR(self.x_m, 1.0, 1e-12);
  EXPECT_NEAR(self.y_m, 2.0, 1e-12);
  // And back.
  const Point2 q = TransferPoint(odom, map, p);
  EXPECT_NEAR(q.x_m, 10.0, 1e-12);
  EXPECT_NEAR(q.y_m, 8.0, 1e-12);
}

}  // namespace
}  // namespace autopilot::estimation
