#include "autopilot/planning/geometric_planner.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace autopilot::planning {
namespace {

const Bounds2d kBounds{0.0, 0.0, 10.0, 10.0};

// A wall at x in [4.8, 5.2] from the floor up to y = 8; the way round is through y > 8.
// `margin_m` shrinks it on every side.
bool InWall(double x_m, double y_m, double margin_m) {
  return x_m > 4.8 + margin_m && x_m < 5.2 - margin_m && y_m < 8.0 - margin_m;
}
bool FreeOfWall(double x_m, double y_m) { return !InWall(x_m, y_m, -1e-12); }

// A closed square ring around (8, 8); its inside cannot be reached from outside.
bool FreeOfRing(double x_m, double y_m) {
  const double d = std::max(std::abs(x_m - 8.0), std::abs(y_m - 8.0));
  return !(d >= 1.0 && d <= 1.3);
}

GeometricPlanner MakePlanner(const GeometricPlanner::Options& options = {}) {
  auto planner = GeometricPlanner::Create(options);
  EXPECT_TRUE(planner.ok()) << planner.status().ToString();
  return std::move(planner).value();
}

// Every waypoint must pass the validity test, consecutive waypoints must be at most
// max_spacing_m apart, and, checked every 1 mm, no point of a segment may lie deeper in the wall
// than half the planner's check resolution (the documented guarantee).
void ExpectValidWallPath(const std::vector<Eigen::Vector2d>& path, const Eigen::Vector2d& start,
                         const Eigen::Vector2d& goal, const GeometricPlanner::Options& options) {
  ASSERT_GE(path.size(), 2u);
  EXPECT_EQ(path.front(), start);
  EXPECT_EQ(path.back(), goal);
  const double margin_m = 0.5 * options.collision_check_resolution_m;
  for (size_t i = 0; i < path.size(); ++i) {
    ASSERT_TRUE(FreeOfWall(path[i].x(), path[i].y())) << "waypoint " << i;
  }
  for (size_t i = 1; i < path.size(); ++i) {
    const Eigen::Vector2d& a = path[i - 1];
    const Eigen::Vector2d& b = path[i];
    const double length_m = (b - a).norm();
    EXPECT_LE(length_m, options.max_waypoint_spacing_m + 1e-9) << "segment " << i;
    const int steps = std::max(1, static_cast<int>(std::ceil(length_m / 0.001)));
    for (int k = 0; k <= steps; ++k) {
      const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(k) / steps);
      ASSERT_FALSE(InWall(p.x(), p.y(), margin_m))
          << "segment " << i << " enters the wall at " << p.transpose();
      ASSERT_TRUE(p.x() >= kBounds.min_x_m && p.x() <= kBounds.max_x_m &&
                  p.y() >= kBounds.min_y_m && p.y() <= kBounds.max_y_m);
    }
  }
}

double Length(const std::vector<Eigen::Vector2d>& path) {
  double length_m = 0.0;
  for (size_t i = 1; i < path.size(); ++i) length_m += (path[i] - path[i - 1]).norm();
  return length_m;
}

class GeometricPlannerAlgorithmTest : public ::testing::TestWithParam<GeometricPlanner::Algorithm> {
};

TEST_P(GeometricPlannerAlgorithmTest, GoesAroundTheWall) {
  GeometricPlanner::Options options;
  options.algorithm = GetParam();
  options.time_limit_s = 0.3;
  options.max_waypoint_spacing_m = 0.25;
  const Eigen::Vector2d start(1.0, 1.0);
  const Eigen::Vector2d goal(9.0, 1.0);

  const auto path = MakePlanner(options).Plan(start, goal, kBounds, FreeOfWall);

  ASSERT_TRUE(path.ok()) << path.status().ToString();
  ExpectValidWallPath(*path, start, goal, options);
  // The shortest way round passes the wall's top corners: about 2 * hypot(3.8, 7.0) + 0.4 m.
  const double shortest_m = 2.0 * std::hypot(3.8, 7.0) + 0.4;
  std::printf("[ planner ] algorithm %d: %zu waypoints, length %.2f m (shortest %.2f m)\n",
              static_cast<int>(GetParam()), path->size(), Length(*path), shortest_m);
  EXPECT_GE(Length(*path), shortest_m - 1e-6);
  EXPECT_LT(Length(*path), 1.5 * shortest_m);  // Simplified: no long detours.
}

INSTANTIATE_TEST_SUITE_P(Algorithms, GeometricPlannerAlgorithmTest,
                         ::testing::Values(GeometricPlanner::Algorithm::kRrtConnect,
                                           GeometricPlanner::Algorithm::kRrtStar));

TEST(GeometricPlannerTest, SameSeedGivesSamePath) {
  const GeometricPlanner planner = MakePlanner();
  const Eigen::Vector2d start(1.0, 1.0);
  const Eigen::Vector2d goal(9.0, 1.0);

  const auto first = planner.Plan(start, goal, kBounds, FreeOfWall);
  // Plans in between must not change the next one.
  GeometricPlanner::Options other;
  other.seed = 99;
  ASSERT_TRUE(MakePlanner(other).Plan({1.0, 9.0}, goal, kBounds, FreeOfWall).ok());
  const auto second = planner.Plan(start, goal, kBounds, FreeOfWall);

  ASSERT_TRUE(first.ok() && second.ok());
  ASSERT_EQ(first->size(), second->size());
  for (size_t i = 0; i < first->size(); ++i) EXPECT_EQ((*first)[i], (*second)[i]) << i;
}

TEST(GeometricPlannerTest, StraightLineWhenNothingIsInTheWay) {
  const Eigen::Vector2d start(1.0, 1.0);
  const Eigen::Vector2d goal(4.0, 5.0);  // 5 m, all left of the wall.
  GeometricPlanner::Options options;
  options.max_waypoint_spacing_m = 1.0;

  const auto path =
      MakePlanner(options).Plan(start, goal, kBounds, [](double, double) { return true; });

  ASSERT_TRUE(path.ok()) << path.status().ToString();
  ASSERT_EQ(path->size(), 6u);  // Simplified to one segment, cut into five 1 m pieces.
  EXPECT_NEAR(Length(*path), 5.0, 1e-9);
}

TEST(GeometricPlannerTest, GoalInsideObstacleIsInvalid) {
  const auto path = MakePlanner().Plan({1.0, 1.0}, {5.0, 4.0}, kBounds, FreeOfWall);

  ASSERT_FALSE(path.ok());
  EXPECT_EQ(path.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(path.status().message().find("goal (5.00, 4.00) is invalid"), std::string::npos)
      << path.status().message();
}

TEST(GeometricPlannerTest, StartInsideObstacleOrOutsideBoundsIsInvalid) {
  const GeometricPlanner planner = MakePlanner();

  const auto in_wall = planner.Plan({5.0, 1.0}, {9.0, 1.0}, kBounds, FreeOfWall);
  ASSERT_FALSE(in_wall.ok());
  EXPECT_NE(in_wall.status().message().find("start"), std::string::npos);

  const auto outside = planner.Plan({-1.0, 1.0}, {9.0, 1.0}, kBounds, FreeOfWall);
  ASSERT_FALSE(outside.ok());
  EXPECT_NE(outside.status().message().find("outside the bounds"), std::string::npos);

  const auto bad_bounds = planner.Plan({1.0, 1.0}, {2.0, 1.0}, Bounds2d{0, 0, -1, 10}, FreeOfWall);
  EXPECT_EQ(bad_bounds.status().code(), core::StatusCode::kInvalidArgument);
}

TEST(GeometricPlannerTest, EnclosedGoalGivesNoPathWithinTheTimeLimit) {
  GeometricPlanner::Options options;
  options.time_limit_s = 0.2;
  const GeometricPlanner planner = MakePlanner(options);

  const auto begin = std::chrono::steady_clock::now();
  const auto path = planner.Plan({1.0, 1.0}, {8.0, 8.0}, kBounds, FreeOfRing);
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();

  ASSERT_FALSE(path.ok());
  EXPECT_EQ(path.status().code(), core::StatusCode::kNotFound);
  EXPECT_NE(path.status().message().find("no path"), std::string::npos);
  EXPECT_NE(path.status().message().find("within 0.20 s"), std::string::npos)
      << path.status().message();
  std::printf("[ planner ] enclosed goal: gave up after %.3f s (limit 0.2 s)\n", elapsed_s);
  EXPECT_LT(elapsed_s, options.time_limit_s + 1.0);  // Generous: shared CI machines.
}

TEST(GeometricPlannerTest, ValidateRejectsBadOptions) {
  EXPECT_TRUE(GeometricPlanner::Options{}.Validate().ok());

  GeometricPlanner::Options bad_time;
  bad_time.time_limit_s = 0.0;
  const core::Status status = bad_time.Validate();
  EXPECT_EQ(status.code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("time_limit_s"), std::string::npos) << status.message();
  EXPECT_FALSE(GeometricPlanner::Create(bad_time).ok());

  GeometricPlanner::Options bad_spacing;
  bad_spacing.max_waypoint_spacing_m = -0.1;
  EXPECT_FALSE(bad_spacing.Validate().ok());

  GeometricPlanner::Options bad_resolution;
  bad_resolution.collision_check_resolution_m = 2.0;
  EXPECT_FALSE(bad_resolution.Validate().ok());
}

}  // namespace
}  // namespace autopilot::planning
