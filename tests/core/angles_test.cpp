#include "autopilot/core/angles.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace autopilot::core {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(WrapAngleRadTest, WrapsIntoMinusPiExclusivePiInclusive) {
  EXPECT_EQ(WrapAngleRad(0.0), 0.0);
  EXPECT_EQ(WrapAngleRad(kPi), kPi);
  EXPECT_EQ(WrapAngleRad(-kPi), kPi);  // One heading, one value.
  EXPECT_DOUBLE_EQ(WrapAngleRad(2.0 * kPi + 0.25), 0.25);
  EXPECT_DOUBLE_EQ(WrapAngleRad(-2.0 * kPi - 0.25), -0.25);
  for (double a = -50.0; a <= 50.0; a += 0.37) {
    const double w = WrapAngleRad(a);
    EXPECT_GT(w, -kPi);
    EXPECT_LE(w, kPi);
    EXPECT_NEAR(std::remainder(w - a, 2.0 * kPi), 0.0, 1e-12);
  }
}

TEST(WrapAngleRadTest, NonFiniteIsReturnedAsItIs) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(WrapAngleRad(inf), inf);
  EXPECT_EQ(WrapAngleRad(-inf), -inf);
  EXPECT_TRUE(std::isnan(WrapAngleRad(std::numeric_limits<double>::quiet_NaN())));
}

}  // namespace
}  // namespace autopilot::core
