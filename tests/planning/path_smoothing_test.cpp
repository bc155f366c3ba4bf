#include "autopilot/planning/path_smoothing.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace autopilot::planning {
namespace {

using V = Eigen::Vector2d;

// A route as the router gives it: densified every 0.3 m, a right-angle corner at (10, 0).
std::vector<V> LCorner() {
  std::vector<V> line;
  for (double x = 0.0; x < 10.0 - 1e-9; x += 0.3) line.emplace_back(x, 0.0);
  for (double y = 0.0; y <= 8.0 + 1e-9; y += 0.3) line.emplace_back(10.0, y);
  return line;
}

// Discrete curvature at interior points.
double MaxCurvature(const std::vector<V>& p) {
  double k = 0.0;
  for (std::size_t i = 1; i + 1 < p.size(); ++i) {
    const V ab = p[i] - p[i - 1], ac = p[i + 1] - p[i - 1], bc = p[i + 1] - p[i];
    const double d = ab.norm() * bc.norm() * ac.norm();
    if (d > 1e-12) k = std::max(k, 2.0 * std::abs(ab.x() * ac.y() - ab.y() * ac.x()) / d);
  }
  return k;
}

TEST(PathSmoothingTest, ARightAngleBecomesAnArcOfTheRadius) {
  const std::vector<V> out = RoundCorners(LCorner(), 1.2);
  EXPECT_LT(MaxCurvature(out), 1.0 / 1.2 + 0.05);
  // The ends stay, the arc starts 1.2 m before the corner and passes 0.41 r inside it.
  EXPECT_NEAR(out.front().x(), 0.0, 1e-9);
  EXPECT_NEAR(out.back().y(), 7.8, 1e-9);  // the last densified point
  double closest = 1e9;
  for (const V& p : out) closest = std::min(closest, (p - V(10.0, 0.0)).norm());
  EXPECT_NEAR(closest, 1.2 * (std::sqrt(2.0) - 1.0), 0.02);
  // Every point is within the corner's inside (x <= 10, y >= 0).
  for (const V& p : out) {
    EXPECT_LE(p.x(), 10.0 + 1e-9);
    EXPECT_GE(p.y(), -1e-9);
  }
}

TEST(PathSmoothingTest, ShortLegsGetASmallerArcAndStraightLinesStay) {
  // An S: two right angles 1 m apart; each arc can use half of the 1 m leg.
  const std::vector<V> s = {{0, 0}, {5, 0}, {5, 1}, {10, 1}};
  const std::vector<V> out = RoundCorners(s, 2.0);
  EXPECT_LT(MaxCurvature(out), 1.0 / 0.5 + 0.1);
  EXPECT_GT(MaxCurvature(out), 1.0 / 0.5 - 0.1);
  const std::vector<V> straight = {{0, 0}, {1, 0.001}, {2, 0}, {3, 0.0}};
  EXPECT_EQ(RoundCorners(straight, 1.0).size(), 2u);  // collinear within 1 degree: merged
  EXPECT_EQ(RoundCorners({{0, 0}, {1, 0}}, 1.0).size(), 2u);
  EXPECT_EQ(RoundCorners(LCorner(), 0.0).size(), LCorner().size());
}

}  // namespace
}  // namespace autopilot::planning
