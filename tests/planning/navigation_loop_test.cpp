// The local planner (10 Hz) and the path follower (50 Hz) together on the sim vehicle: a drive
// along a straight route past a box that sits on it, on a virtual clock. The parts are tested
// on their own elsewhere; this checks they work as one loop (no collision, arrival, the plan
// slides round the box and comes back).

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "autopilot/control/path_follower.hpp"
#include "autopilot/planning/local_planner.hpp"
#include "autopilot/sim/vehicle.hpp"

namespace autopilot::planning {
namespace {

using mapping::Costmap2d;

TEST(NavigationLoopTest, DrivesPastABoxOnTheRouteAndStopsAtTheEnd) {
  // 20 x 20 m at 5 cm around the route; a 0.4 m box whose centre is 0.1 m left of the route.
  Costmap2d grid;
  grid.width = 400;
  grid.height = 400;
  grid.resolution_m = 0.05;
  grid.origin_x_m = -4.0;
  grid.origin_y_m = -10.0;
  grid.cells.assign(400U * 400U, Costmap2d::kFree);
  std::vector<Eigen::Vector2d> box;
  for (int row = 0; row < grid.height; ++row) {
    for (int col = 0; col < grid.width; ++col) {
      const double x = grid.CellCentreX(col);
      const double y = grid.CellCentreY(row);
      if (std::abs(x - 5.0) <= 0.2 && std::abs(y - 0.1) <= 0.2) {
        grid.cells[static_cast<std::size_t>(row * grid.width + col)] = Costmap2d::kLethal;
        box.emplace_back(x, y);
      }
    }
  }
  std::vector<Eigen::Vector2d> route;
  for (double x = 0.0; x <= 12.0 + 1e-9; x += 0.3) route.emplace_back(x, 0.0);

  LocalPlanner::Options planner_options;
  planner_options.ompl_max_iterations = 300;  // repeatable if it is ever needed
  planner_options.ompl_time_budget_s = 5.0;
  auto planner = LocalPlanner::Create(planner_options);
  ASSERT_TRUE(planner.ok());
  auto follower = control::PathFollower::Create({});
  ASSERT_TRUE(follower.ok());
  sim::Vehicle car(sim::VehicleOptions{}, {0.0, 0.0, 0.0});

  constexpr double kDt = 0.02;
  double free_distance_m = 0.0;
  double driven_since_plan_m = 0.0;
  double min_clearance_m = 1e9;
  double max_offset_m = 0.0;
  int slid_plans = 0;
  bool arrived = false;
  double t_s = 0.0;
  for (int k = 0; k < 3000 && !arrived; ++k, t_s += kDt) {
    const sim::VehicleState& s = car.state();
    if (k % 5 == 0) {  // 10 Hz
      const auto plan = planner->Plan(route, {s.x_m, s.y_m, s.yaw_rad}, grid);
      ASSERT_TRUE(plan.ok()) << plan.status().ToString();
      ASSERT_NE(plan->status, LocalPlanStatus::kBlocked) << plan->reason << " at t=" << t_s;
      slid_plans += plan->status == LocalPlanStatus::kSlid ? 1 : 0;
      std::vector<Eigen::Vector2d> path;
      for (const PathPose& p : plan->waypoints) path.emplace_back(p.x_m, p.y_m);
      follower->SetPath(path);
      free_distance_m = plan->free_distance_m;
      driven_since_plan_m = 0.0;
    }
    control::FollowerObstacle obstacle;
    obstacle.distance_m = free_distance_m - driven_since_plan_m;
    const control::FollowerOutput out =
        follower->Update({s.x_m, s.y_m, s.yaw_rad, s.speed_mps}, obstacle, kDt);
    const double x0 = s.x_m;
    const double y0 = s.y_m;
    car.Step({out.speed_mps, out.steering_rad}, kDt);
    const sim::VehicleState& n = car.state();
    driven_since_plan_m += std::hypot(n.x_m - x0, n.y_m - y0);
    max_offset_m = std::max(max_offset_m, std::abs(n.y_m));
    // Clearance of the footprint circles to the box's cells.
    for (const FootprintCircle& c : planner_options.footprint) {
      const Eigen::Vector2d centre(n.x_m + c.offset_x_m * std::cos(n.yaw_rad),
                                   n.y_m + c.offset_x_m * std::sin(n.yaw_rad));
      for (const Eigen::Vector2d& q : box) {
        min_clearance_m = std::min(min_clearance_m, (q - centre).norm() - c.radius_m);
      }
    }
    arrived = out.arrived;
  }
  const double end_error_m = std::hypot(car.state().x_m - 12.0, car.state().y_m);
  std::printf(
      "[ loop ] arrived %d after %.1f s, %d slid plans, clearance to the box %.3f m, "
      "largest offset from the route %.2f m, %.3f m from the end\n",
      arrived ? 1 : 0, t_s, slid_plans, min_clearance_m, max_offset_m, end_error_m);
  EXPECT_TRUE(arrived);
  EXPECT_GT(slid_plans, 0);
  // The cushion is 0.1 m; the car follows the slid path within a few cm.
  EXPECT_GT(min_clearance_m, 0.05);
  EXPECT_GT(max_offset_m, 0.2);  // it went round the box, not through it
  EXPECT_LT(max_offset_m, 1.0);
  EXPECT_LT(end_error_m, 0.10);
  EXPECT_LT(std::abs(car.state().y_m), 0.05);  // back on the route at the end
}

}  // namespace
}  // namespace autopilot::planning
