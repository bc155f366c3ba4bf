#include "autopilot/planning/local_planner.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

namespace autopilot::planning {
namespace {

using mapping::Costmap2d;

// A free 20 m x 20 m costmap at 5 cm centred on (5, 0).
Costmap2d FreeGrid() {
  Costmap2d g;
  g.width = 400;
  g.height = 400;
  g.resolution_m = 0.05;
  g.origin_x_m = -5.0;
  g.origin_y_m = -10.0;
  g.cells.assign(400U * 400U, Costmap2d::kFree);
  return g;
}

// Marks the cells whose centres lie in the box lethal; returns those centres (the obstacle
// points, ground truth for clearance checks).
std::vector<Eigen::Vector2d> AddBox(Costmap2d* g, double x0, double y0, double x1, double y1) {
  std::vector<Eigen::Vector2d> points;
  for (int row = 0; row < g->height; ++row) {
    for (int col = 0; col < g->width; ++col) {
      const double x = g->CellCentreX(col);
      const double y = g->CellCentreY(row);
      if (x >= x0 && x <= x1 && y >= y0 && y <= y1) {
        g->cells[static_cast<std::size_t>(row * g->width + col)] = Costmap2d::kLethal;
        points.emplace_back(x, y);
      }
    }
  }
  return points;
}

std::vector<Eigen::Vector2d> StraightRoute() {
  std::vector<Eigen::Vector2d> route;
  for (double x = -2.0; x <= 12.0 + 1e-9; x += 0.3) route.emplace_back(x, 0.0);
  return route;
}

LocalPlanner MakePlanner(const LocalPlanner::Options& options = {}) {
  auto planner = LocalPlanner::Create(options);
  EXPECT_TRUE(planner.ok()) << planner.status().ToString();
  return std::move(planner).value();
}

// Smallest clearance (m) of the footprint circles along the path to the obstacle points:
// distance from circle centre to point minus the circle radius.
double MinClearance(const std::vector<PathPose>& path, const std::vector<Eigen::Vector2d>& points,
                    const LocalPlanner::Options& o) {
  double best = 1e9;
  for (const PathPose& p : path) {
    for (const FootprintCircle& c : o.footprint) {
      const Eigen::Vector2d centre(p.x_m + c.offset_x_m * std::cos(p.yaw_rad),
                                   p.y_m + c.offset_x_m * std::sin(p.yaw_rad));
      for (const Eigen::Vector2d& q : points) {
        best = std::min(best, (q - centre).norm() - c.radius_m);
      }
    }
  }
  return best;
}

// Largest curvature of the circle through three consecutive points (1/m).
double MaxCurvature(const std::vector<PathPose>& path) {
  double best = 0.0;
  for (std::size_t i = 1; i + 1 < path.size(); ++i) {
    const Eigen::Vector2d a(path[i - 1].x_m, path[i - 1].y_m);
    const Eigen::Vector2d b(path[i].x_m, path[i].y_m);
    const Eigen::Vector2d c(path[i + 1].x_m, path[i + 1].y_m);
    const double ab = (b - a).norm();
    const double bc = (c - b).norm();
    const double ca = (a - c).norm();
    if (ab < 1e-6 || bc < 1e-6 || ca < 1e-6) continue;
    const double cross = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
    best = std::max(best, 2.0 * std::abs(cross) / (ab * bc * ca));
  }
  return best;
}

TEST(LocalPlannerTest, TwoCirclesCoverTheChassisRectangle) {
  // The default chassis: 0.45 x 0.34 m, 0.095 m behind the rear axle (the Options' default).
  const std::vector<FootprintCircle> c = TwoCircleFootprint(0.45, 0.34, 0.095);
  ASSERT_EQ(c.size(), 2u);
  const LocalPlanner::Options defaults;
  ASSERT_EQ(defaults.footprint.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_NEAR(c[i].offset_x_m, defaults.footprint[i].offset_x_m, 1e-9);
    EXPECT_NEAR(c[i].radius_m, defaults.footprint[i].radius_m, 5e-4);
  }
  // Every point of the rectangle is inside a circle; a point just outside its corner is not.
  const auto covered = [&](double x, double y) {
    for (const FootprintCircle& k : c)
      if (std::hypot(x - k.offset_x_m, y) <= k.radius_m + 1e-12) return true;
    return false;
  };
  for (double x = -0.095; x <= 0.355 + 1e-9; x += 0.005)
    for (double y = -0.17; y <= 0.17 + 1e-9; y += 0.005)
      EXPECT_TRUE(covered(x, y)) << x << "," << y;
  EXPECT_FALSE(covered(0.355 + 0.01, 0.17 + 0.01));
}

TEST(LocalPlannerTest, CropsTheRouteFromTheRobotsProjection) {
  const LocalPlanner planner = MakePlanner();
  double start_s = 0.0;
  const auto poses = planner.CropRoute(StraightRoute(), PathPose{1.0, 0.4, 0.0}, &start_s);
  EXPECT_NEAR(start_s, 3.0, 1e-9);  // route starts at x = -2
  ASSERT_EQ(poses.size(), 25U);     // 6 m every 0.25 m, both ends
  EXPECT_NEAR(poses.front().x_m, 1.0, 1e-9);
  EXPECT_NEAR(poses.back().x_m, 7.0, 1e-9);
  for (const PathPose& p : poses) {
    EXPECT_NEAR(p.y_m, 0.0, 1e-12);
    EXPECT_NEAR(p.yaw_rad, 0.0, 1e-12);
  }
  // Near the route's end the crop stops at its last point.
  const auto tail = planner.CropRoute(StraightRoute(), PathPose{10.0, 0.0, 0.0}, &start_s);
  EXPECT_NEAR(tail.back().x_m, StraightRoute().back().x(), 1e-9);
}

TEST(LocalPlannerTest, FreeRouteIsFollowedAsIs) {
  const LocalPlanner planner = MakePlanner();
  const auto plan = planner.Plan(StraightRoute(), PathPose{0.0, 0.0, 0.0}, FreeGrid());
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_EQ(plan->status, LocalPlanStatus::kFollowRoute);
  EXPECT_LT(plan->blocked_at_s_m, 0.0);
  EXPECT_EQ(plan->waypoints.size(), 25U);
  EXPECT_TRUE(std::isinf(plan->free_distance_m));
}

TEST(LocalPlannerTest, SlidesAroundAnObstacleNextToThePathAndReturnsToTheRoute) {
  const LocalPlanner::Options o;
  const LocalPlanner planner = MakePlanner(o);
  Costmap2d grid = FreeGrid();
  // A 0.3 m box whose lower edge is 0.1 m left of the route, at x = 3.
  const auto points = AddBox(&grid, 2.85, 0.1, 3.15, 0.4);
  const auto plan = planner.Plan(StraightRoute(), PathPose{0.0, 0.0, 0.0}, grid);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  ASSERT_EQ(plan->status, LocalPlanStatus::kSlid) << plan->reason;
  const auto& path = plan->waypoints;
  const double clearance = MinClearance(path, points, o);
  const double curvature = MaxCurvature(path);
  std::printf(
      "[ sliding ] %d iterations, max displacement %.2f m, clearance %.3f m, "
      "max curvature %.2f 1/m\n",
      plan->slide_iterations, plan->max_displacement_m, clearance, curvature);
  // Clears by the cushion (0.1 m), up to the distance field's half-cell-diagonal error.
  EXPECT_GE(clearance, o.safety_cushion_m - 0.5 * std::sqrt(2.0) * grid.resolution_m);
  // Away from the obstacle (right, y < 0), and not far more than needed.
  const auto at_obstacle = std::min_element(
      path.begin(), path.end(),
      [](const auto& a, const auto& b) { return std::abs(a.x_m - 3.0) < std::abs(b.x_m - 3.0); });
  EXPECT_LT(at_obstacle->y_m, -0.1);
  EXPECT_LT(plan->max_displacement_m, 0.6);
  // Smooth: drivable by the car (curvature below 1 / 0.54 m) with a margin.
  EXPECT_LT(curvature, 0.5 / o.turning_radius_m);
  // Back on the route 3 sigma (2.4 m) past the obstacle, and untouched well before it.
  for (const PathPose& p : path) {
    if (p.x_m > 3.15 + 3.0 * o.chain_sigma_m) {
      EXPECT_NEAR(p.y_m, 0.0, 0.02) << p.x_m;
    }
  }
  EXPECT_NEAR(path.front().y_m, 0.0, 0.05);
}

TEST(LocalPlannerTest, WallAcrossTheCorridorGivesNoPathByBothMeans) {
  LocalPlanner::Options o;
  o.ompl_time_budget_s = 0.1;
  const LocalPlanner planner = MakePlanner(o);
  Costmap2d grid = FreeGrid();
  // Corridor walls at y = +-1.2 and a wall across it at x = 3.
  AddBox(&grid, -5.0, 1.2, 15.0, 1.4);
  AddBox(&grid, -5.0, -1.4, 15.0, -1.2);
  AddBox(&grid, 3.0, -1.3, 3.2, 1.3);
  const auto plan = planner.Plan(StraightRoute(), PathPose{0.0, 0.0, 0.0}, grid);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_EQ(plan->status, LocalPlanStatus::kBlocked);
  EXPECT_TRUE(plan->waypoints.empty());
  EXPECT_NE(plan->reason.find("sliding needs more than 1.50 m"), std::string::npos) << plan->reason;
  EXPECT_NE(plan->reason.find("OMPL found no path"), std::string::npos) << plan->reason;
  // The first collision: the front circle (0.2425 + 0.204 + 0.1 ahead) reaches x = 3 at about
  // x = 2.45; the route starts at x = -2.
  EXPECT_NEAR(plan->blocked_at_s_m, 2.0 + 2.45, 0.3);
  // The front circle (0.2425 + 0.204 m ahead of base_link) touches the wall's first cell
  // centre (x = 3.025) with base_link at x = 2.5785; the free distance is the last free
  // waypoint's (every 0.25 m from the robot at x = 0): never more, less by under one spacing.
  EXPECT_LE(plan->free_distance_m, 2.5785);
  EXPECT_GT(plan->free_distance_m, 2.5785 - o.waypoint_spacing_m);

  // Sliding alone (no fallback) says the same without OMPL.
  o.ompl_fallback = false;
  const auto slide_only = MakePlanner(o).Plan(StraightRoute(), PathPose{0.0, 0.0, 0.0}, grid);
  ASSERT_TRUE(slide_only.ok());
  EXPECT_EQ(slide_only->status, LocalPlanStatus::kBlocked);
  EXPECT_EQ(slide_only->reason.find("OMPL"), std::string::npos);
}

TEST(LocalPlannerTest, OmplGoesAroundAUShapeWhereSlidingFails) {
  LocalPlanner::Options o;
  o.look_ahead_m = 8.0;
  // An iteration count ends the search, so the result does not depend on the CPU's speed;
  // the time budget is only a cap.
  o.ompl_max_iterations = 300;
  o.ompl_time_budget_s = 5.0;
  o.seed = 2;  // aborted inside OMPL's Dubins asserts before SafeDubinsStateSpace
  const LocalPlanner planner = MakePlanner(o);
  Costmap2d grid = FreeGrid();
  // A U open towards the robot, straddling the route: bottom at x = 4, arms to x = 2.
  std::vector<Eigen::Vector2d> points = AddBox(&grid, 4.0, -1.6, 4.2, 1.6);
  for (const auto& arm : {AddBox(&grid, 2.0, 1.4, 4.2, 1.6), AddBox(&grid, 2.0, -1.6, 4.2, -1.4)}) {
    points.insert(points.end(), arm.begin(), arm.end());
  }
  const auto plan = planner.Plan(StraightRoute(), PathPose{0.0, 0.0, 0.0}, grid);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  ASSERT_EQ(plan->status, LocalPlanStatus::kOmpl) << plan->reason;
  const auto& path = plan->waypoints;
  ASSERT_GE(path.size(), 10U);
  const double clearance = MinClearance(path, points, o);
  const double curvature = MaxCurvature(path);
  double length = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) {
    length += std::hypot(path[i].x_m - path[i - 1].x_m, path[i].y_m - path[i - 1].y_m);
  }
  std::printf(
      "[ ompl ] %zu waypoints, length %.2f m, clearance %.3f m, max curvature %.2f 1/m "
      "(limit %.2f)\n",
      path.size(), length, clearance, curvature, 1.0 / o.turning_radius_m);
  // Starts at the robot, ends on the route beyond the U.
  EXPECT_NEAR(path.front().x_m, 0.0, 1e-6);
  EXPECT_NEAR(path.front().y_m, 0.0, 1e-6);
  EXPECT_GT(path.back().x_m, 4.2 + 0.5);
  EXPECT_NEAR(path.back().y_m, 0.0, 0.1);
  // Collision-free with the cushion (less the distance field's half-cell diagonal and half the
  // motion check step) and within the turning radius (2 % for the discretisation).
  EXPECT_GE(clearance, o.safety_cushion_m - 0.5 * std::sqrt(2.0) * grid.resolution_m -
                           0.5 * o.ompl_check_step_m);
  EXPECT_LE(curvature, 1.02 / o.turning_radius_m);
  // Around the U, not through it: some point beyond the arms.
  const bool around = std::any_of(path.begin(), path.end(),
                                  [](const PathPose& p) { return std::abs(p.y_m) > 1.6; });
  EXPECT_TRUE(around);
  EXPECT_LT(length, 20.0);

  // Bounded by iterations and seeded, the plan repeats.
  const auto again = planner.Plan(StraightRoute(), PathPose{0.0, 0.0, 0.0}, grid);
  ASSERT_TRUE(again.ok());
  ASSERT_EQ(again->waypoints.size(), path.size());
  for (std::size_t i = 0; i < path.size(); ++i) {
    EXPECT_DOUBLE_EQ(again->waypoints[i].x_m, path[i].x_m) << i;
    EXPECT_DOUBLE_EQ(again->waypoints[i].y_m, path[i].y_m) << i;
  }
}

TEST(LocalPlannerTest, RobotInsideAnObstacleIsBlocked) {
  const LocalPlanner planner = MakePlanner();
  Costmap2d grid = FreeGrid();
  AddBox(&grid, -0.2, -0.2, 0.4, 0.2);
  const auto plan = planner.Plan(StraightRoute(), PathPose{0.0, 0.0, 0.0}, grid);
  ASSERT_TRUE(plan.ok());
  EXPECT_EQ(plan->status, LocalPlanStatus::kBlocked);
}

TEST(LocalPlannerTest, BadInputIsRefused) {
  const LocalPlanner planner = MakePlanner();
  EXPECT_EQ(planner.Plan({}, PathPose{}, FreeGrid()).status().code(),
            core::StatusCode::kInvalidArgument);
  EXPECT_FALSE(planner.Plan(StraightRoute(), PathPose{std::nan(""), 0, 0}, FreeGrid()).ok());
  EXPECT_FALSE(planner.Plan(StraightRoute(), PathPose{}, Costmap2d{}).ok());
  LocalPlanner::Options o;
  o.footprint.clear();
  EXPECT_NE(o.Validate().message().find("footprint"), std::string::npos);
  o = {};
  o.turning_radius_m = 0.0;
  EXPECT_NE(o.Validate().message().find("turning_radius_m"), std::string::npos);
  o = {};
  o.ompl_time_budget_s = -1.0;
  EXPECT_FALSE(LocalPlanner::Create(o).ok());
}

}  // namespace
}  // namespace autopilot::planning
