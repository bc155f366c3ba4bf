#include "autopilot/estimation/icp_matcher.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace autopilot::estimation {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;

struct Segment {
  Eigen::Vector2d a;
  Eigen::Vector2d b;
};

// A 10 m x 7 m room in the world frame with three boxes, none symmetric with the room.
std::vector<Segment> Room() {
  std::vector<Segment> s;
  auto add_box = [&s](double x0, double y0, double x1, double y1) {
    s.push_back({{x0, y0}, {x1, y0}});
    s.push_back({{x1, y0}, {x1, y1}});
    s.push_back({{x1, y1}, {x0, y1}});
    s.push_back({{x0, y1}, {x0, y0}});
  };
  add_box(-4.0, -3.0, 6.0, 4.0);  // Walls.
  add_box(2.0, 1.0, 2.6, 1.8);    // Boxes.
  add_box(-2.5, -2.2, -1.7, -1.5);
  add_box(3.5, -2.0, 4.0, -0.8);
  return s;
}

// Range along the ray from `origin` in direction `dir`, or nullopt when nothing is hit.
std::optional<double> CastRay(const std::vector<Segment>& room, const Eigen::Vector2d& origin,
                              const Eigen::Vector2d& dir) {
  std::optional<double> best;
  for (const Segment& seg : room) {
    const Eigen::Vector2d e = seg.b - seg.a;
    const double denom = dir.x() * (-e.y()) - dir.y() * (-e.x());
    if (std::abs(denom) < 1e-12) continue;
    const Eigen::Vector2d w = seg.a - origin;
    // Solve origin + t * dir = a + s * e (Cramer's rule).
    const double t = (w.x() * (-e.y()) - w.y() * (-e.x())) / denom;
    const double s = (dir.x() * w.y() - dir.y() * w.x()) / denom;
    if (t > 1e-9 && s >= 0.0 && s <= 1.0 && (!best || t < *best)) best = t;
  }
  return best;
}

// A lidar scan with one beam per degree, points in the sensor's frame, Gaussian range noise.
std::vector<Eigen::Vector2d> Scan(const Pose2d& world_from_sensor, double range_stddev_m,
                                  std::mt19937& rng) {
  const std::vector<Segment> room = Room();
  std::normal_distribution<double> noise(0.0, range_stddev_m);
  const Eigen::Vector2d origin(world_from_sensor.x_m, world_from_sensor.y_m);
  std::vector<Eigen::Vector2d> points;
  for (int i = 0; i < 360; ++i) {
    const double bearing_rad = i * kDegToRad;
    const double world_angle_rad = world_from_sensor.yaw_rad + bearing_rad;
    const Eigen::Vector2d direction(std::cos(world_angle_rad), std::sin(world_angle_rad));
    const auto range = CastRay(room, origin, direction);
    if (!range) continue;
    const double r = *range + noise(rng);
    points.emplace_back(r * std::cos(bearing_rad), r * std::sin(bearing_rad));
  }
  return points;
}


double WrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

IcpMatcher MakeMatcher(const IcpMatcher::Options& options = {}) {
  auto matcher = IcpMatcher::Create(options);
  EXPECT_TRUE(matcher.ok()) << matcher.status().ToString();
  return std::move(matcher).value();
}

class IcpMatcherOffsetTest : public ::testing::TestWithParam<IcpMatcher::Method> {};

TEST_P(IcpMatcherOffsetTest, RecoversKnownOffsetInSyntheticRoom) {
  std::mt19937 rng(42);
  const Pose2d world_from_reference{0.3, 0.2, 10.0 * kDegToRad};
  const Pose2d reference_from_current{0.2, -0.1, 5.0 * kDegToRad};  // Ground truth.
  const Pose2d world_from_current = Compose(world_from_reference, reference_from_current);
  const auto reference = Scan(world_from_reference, 0.005, rng);
  const auto current = Scan(world_from_current, 0.005, rng);
  ASSERT_GT(reference.size(), 350u);

  IcpMatcher::Options options;
  options.method = GetParam();
  const IcpResult r = MakeMatcher(options).Match(reference, current, Pose2d{});

  ASSERT_TRUE(r.valid) << r.reason;
  const double err_x_m = r.reference_from_current.x_m - reference_from_current.x_m;
  const double err_y_m = r.reference_from_current.y_m - reference_from_current.y_m;
  const double err_yaw_rad =
      WrapAngle(r.reference_from_current.yaw_rad - reference_from_current.yaw_rad);
  std::printf("[ icp ] method %d: error %.5f m, %.4f deg; goodness %.3f, %d iterations\n",
              static_cast<int>(GetParam()), std::hypot(err_x_m, err_y_m), err_yaw_rad / kDegToRad,
              r.goodness, r.iterations);
  EXPECT_LT(std::hypot(err_x_m, err_y_m), 0.02);
  EXPECT_LT(std::abs(err_yaw_rad), 0.5 * kDegToRad);
  EXPECT_GT(r.goodness, 0.9);
  EXPECT_LE(r.goodness, 1.0);
  EXPECT_GT(r.iterations, 0);
  EXPECT_TRUE(r.reason.empty());

  // The covariance is a symmetric positive-definite 3x3 matrix.
  EXPECT_LT((r.covariance - r.covariance.transpose()).norm(), 1e-9);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(r.covariance);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
}

INSTANTIATE_TEST_SUITE_P(Methods, IcpMatcherOffsetTest,
                         ::testing::Values(IcpMatcher::Method::kClassic,
                                           IcpMatcher::Method::kLevenbergMarquardt));

TEST(IcpMatcherTest, UsesTheInitialGuess) {
  std::mt19937 rng(7);
  const Pose2d world_from_reference{-1.0, 0.5, -20.0 * kDegToRad};
  const Pose2d reference_from_current{0.6, 0.3, 25.0 * kDegToRad};
  const auto reference = Scan(world_from_reference, 0.005, rng);
  const auto current = Scan(Compose(world_from_reference, reference_from_current), 0.005, rng);
  const Pose2d guess{0.5, 0.35, 22.0 * kDegToRad};  // What wheel odometry would give.

  const IcpResult r = MakeMatcher().Match(reference, current, guess);

  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_NEAR(r.reference_from_current.x_m, reference_from_current.x_m, 0.02);
  EXPECT_NEAR(r.reference_from_current.y_m, reference_from_current.y_m, 0.02);
  EXPECT_NEAR(WrapAngle(r.reference_from_current.yaw_rad - reference_from_current.yaw_rad), 0.0,
              0.5 * kDegToRad);
}

TEST(IcpMatcherTest, DropsNonFinitePoints) {
  std::mt19937 rng(3);
  const Pose2d world_from_reference{0.0, 0.0, 0.0};
  const Pose2d reference_from_current{0.1, 0.05, -3.0 * kDegToRad};
  const auto reference = Scan(world_from_reference, 0.005, rng);
  auto current = Scan(Compose(world_from_reference, reference_from_current), 0.005, rng);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  current.emplace_back(nan, 1.0);
  current.emplace_back(inf, 0.0);

  const IcpResult r = MakeMatcher().Match(reference, current, Pose2d{});

  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_NEAR(r.reference_from_current.x_m, 0.1, 0.02);
  EXPECT_NEAR(r.reference_from_current.y_m, 0.05, 0.02);
}

TEST(IcpMatcherTest, EmptyScanIsInvalid) {
  std::mt19937 rng(1);
  const auto reference = Scan(Pose2d{}, 0.005, rng);
  const IcpMatcher matcher = MakeMatcher();

  const IcpResult empty_current = matcher.Match(reference, {}, Pose2d{});
  EXPECT_FALSE(empty_current.valid);
  EXPECT_NE(empty_current.reason.find("too few points"), std::string::npos) << empty_current.reason;

  const IcpResult empty_reference = matcher.Match({}, reference, Pose2d{});
  EXPECT_FALSE(empty_reference.valid);
  EXPECT_FALSE(empty_reference.reason.empty());
}

TEST(IcpMatcherTest, TooFewPointsIsInvalid) {
  std::mt19937 rng(1);
  const auto reference = Scan(Pose2d{}, 0.005, rng);
  const std::vector<Eigen::Vector2d> few(reference.begin(), reference.begin() + 10);
  IcpMatcher::Options options;
  options.min_points = 30;

  const IcpResult r = MakeMatcher(options).Match(reference, few, Pose2d{});

  EXPECT_FALSE(r.valid);
  EXPECT_NE(r.reason.find("current 10"), std::string::npos) << r.reason;
}

TEST(IcpMatcherTest, LowGoodnessIsInvalid) {
  std::mt19937 rng(5);
  const auto reference = Scan(Pose2d{}, 0.005, rng);
  auto current = reference;
  // A cluster of points 20 m away that nothing in the reference can explain.
  for (int i = 0; i < 300; ++i) current.emplace_back(20.0 + 0.01 * i, 20.0);
  IcpMatcher::Options options;
  options.min_goodness = 0.8;

  const IcpResult r = MakeMatcher(options).Match(reference, current, Pose2d{});

  EXPECT_FALSE(r.valid);
  EXPECT_LT(r.goodness, 0.8);
  EXPECT_NE(r.reason.find("goodness"), std::string::npos) << r.reason;
}

TEST(IcpMatcherTest, ValidateRejectsBadOptions) {
  EXPECT_TRUE(IcpMatcher::Options{}.Validate().ok());

  IcpMatcher::Options bad_goodness;
  bad_goodness.min_goodness = 1.5;
  const core::Status status = bad_goodness.Validate();
  EXPECT_EQ(status.code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("min_goodness"), std::string::npos) << status.message();
  EXPECT_FALSE(IcpMatcher::Create(bad_goodness).ok());

  IcpMatcher::Options bad_distances;
  bad_distances.min_correspondence_distance_m = 2.0;  // Above the maximum.
  EXPECT_FALSE(bad_distances.Validate().ok());

  IcpMatcher::Options bad_iterations;
  bad_iterations.max_iterations = 0;
  EXPECT_FALSE(bad_iterations.Validate().ok());

  IcpMatcher::Options nan_stddev;
  nan_stddev.point_stddev_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(nan_stddev.Validate().ok());
}

}  // namespace
}  // namespace autopilot::estimation
