#pragma once
// The local planner (10 Hz): the thesis's "sliding waypoints" over the local costmap, with an
// OMPL fallback for an Ackermann car when sliding cannot free the path.
//
// 1. The global route (a polyline in the costmap's frame) is cropped to look_ahead_m from the
// robot's
//    projection on it and sampled every waypoint_spacing_m.
// 2. Circle-point collision checks: the footprint is a set of circles along base_link x; a
//    waypoint collides when an obstacle point (a costmap cell with cost >= obstacle_cost, taken
//    at its centre) lies within a circle's radius + safety_cushion_m. The check reads an exact
//    Euclidean distance field of the obstacle points (OpenCV), so it tests every point at once;
//    it is exact at cell centres and within resolution / sqrt(2) elsewhere.
// 3. Sliding: the worst colliding waypoint moves along the route's normal, away from the
//    obstacle (up the distance field's gradient), by slide_step_m; its neighbours follow as a
//    chain with displacement decaying as exp(-s^2 / (2 chain_sigma_m^2)) with arc distance s.
//    Repeated until no waypoint collides, or some waypoint would move more than
//    max_displacement_m: no path by sliding.
// 4. Fallback: OMPL's RRT* in a Dubins state space (forward only, as the controller drives) with
//    the car's turning_radius_m, from the robot pose to the farthest collision-free route waypoint
//    within the look-ahead, inside the costmap; time-bounded (ompl_time_budget_s, optionally also
//    an iteration count), the path then shortened by OMPL's PathSimplifier (vertex reduction and
//    shortcuts, each re-checked) and interpolated along its Dubins curves, so its
//    curvature stays <= 1 / turning_radius_m. No path: the plan is kBlocked, with the route
//    distance of the first collision, so the router can block that edge and re-route.
//
// Units and frames: SI; route, robot pose and output in the costmap's frame (the navigation
// shell passes the odom frame, REP-105: the route comes in through the estimate's map -> odom
// transform, so a GNSS correction moves the route, never the obstacles).
// Thread-safety: Plan() is const and keeps no state; one call at a time per instance. Seeding:
// the first Create() sets OMPL's process-wide seed; every plan seeds its own sampler, RRT* and
// simplifier with Options::seed, so a plan bounded by ompl_max_iterations repeats exactly for
// the same inputs; one ended by the time budget depends on CPU speed.
// Clock: the OMPL time budget is wall-clock time read inside OMPL (the one clock read here).
// Edges: an empty route, a non-finite pose or a costmap without cells is InvalidArgument.
// Cells outside the costmap are free for sliding and out of bounds for OMPL; unknown cells are
// free unless unknown_is_obstacle. A robot whose own footprint (without cushion) collides gets
// kBlocked. OMPL 1.5's Dubins code aborts on pose pairs at a path-type boundary; such pairs are
// turned by <= 1e-3 rad first (local_planner.cpp), so an OMPL waypoint may sit up to ~1 cm off
// the curve through its neighbours.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/mapping/costmap.hpp"

namespace autopilot::planning {

// A pose on a path, in the costmap's frame: position of base_link and heading.
struct PathPose {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

// A footprint circle centred offset_x_m ahead of base_link on its x axis.
struct FootprintCircle {
  double offset_x_m = 0.0;
  double radius_m = 0.2;
};

// A length_m x width_m rectangle starting rear_overhang_m behind base_link, covered by two
// circles (each over one half of it).
std::vector<FootprintCircle> TwoCircleFootprint(double length_m, double width_m,
                                                double rear_overhang_m);

enum class LocalPlanStatus {
  kFollowRoute,  // the cropped route is free
  kSlid,         // sliding waypoints freed it
  kOmpl,         // sliding could not; OMPL found a way round
  kBlocked,      // neither: report the edge blocked and re-route
};
const char* LocalPlanStatusName(LocalPlanStatus status);

struct LocalPlan {
  LocalPlanStatus status = LocalPlanStatus::kBlocked;
  std::vector<PathPose> waypoints;  // from near the robot to the look-ahead; empty when blocked
  double route_start_s_m = 0.0;     // route arc length of the robot's projection
  double blocked_at_s_m = -1.0;     // route arc length of the first collision; -1 if none
  double max_displacement_m = 0.0;  // largest slide of a waypoint (kSlid)
  int slide_iterations = 0;
  // How far the footprint (without cushion) can go along the waypoints (the cropped route when
  // blocked) before it touches an obstacle, m; +inf if it never does. The controller's
  // FollowerObstacle::distance_m, less what the robot has driven since the plan.
  double free_distance_m = 0.0;
  std::string reason;  // kBlocked: why
  // kBlocked because the footprint where the robot stands already touches an obstacle (someone
  // stepped close, a box it brushed): nothing ahead on the route is to blame.
  bool touching = false;
};

class LocalPlanner {
 public:
  struct Options {
    double look_ahead_m = 6.0;         // route length planned over, (0.5, 50]
    double waypoint_spacing_m = 0.25;  // (0.01, 2]
    // Default: the 0.45 x 0.34 m chassis (rear overhang 0.095 m) covered by two circles.
    std::vector<FootprintCircle> footprint = {{0.0175, 0.204}, {0.2425, 0.204}};
    double safety_cushion_m = 0.10;   // clearance added to every circle, [0, 2]
    double slide_step_m = 0.05;       // (0, 1]
    double chain_sigma_m = 0.8;       // spread of the chain, (0, 10]
    double max_displacement_m = 1.5;  // beyond this sliding gives up, (0, 10]
    int max_slide_iterations = 5000;  // [1, 1e6]
    std::uint8_t obstacle_cost = mapping::Costmap2d::kLethal;  // cells >= this are obstacles,
                                                               // [1, 254]
    bool unknown_is_obstacle = false;
    // OMPL fallback.
    bool ompl_fallback = true;
    double turning_radius_m = 0.54;     // wheelbase / tan(max steering) = 0.26 / tan(0.45), (0, 20]
    double ompl_time_budget_s = 0.15;   // (0, 10]
    unsigned ompl_max_iterations = 0;   // 0: the time budget alone ends the search
    double ompl_max_step_m = 2.0;       // RRT* range, (0, 20]
    double ompl_bounds_margin_m = 3.0;  // sampling box: start and goal's box grown by this,
                                        // cut to the costmap, [0.5, 50]
    double ompl_goal_bias = 0.1;        // RRT* goal sampling probability, [0, 1]
    double ompl_check_step_m = 0.05;    // states checked along each motion this far apart
                                        // (state-space distance), (0, 1]; the clearance between
                                        // them may dip by up to half of it
    double ompl_goal_tolerance_m = 0.05;  // state-space distance to the goal pose, (0, 2]
    std::uint32_t seed = 1;

    core::Status Validate() const;
  };

  static core::StatusOr<LocalPlanner> Create(const Options& options);

  core::StatusOr<LocalPlan> Plan(const std::vector<Eigen::Vector2d>& route, const PathPose& robot,
                                 const mapping::Costmap2d& costmap) const;

  // The parts, for tests and benchmarks.
  // Route from the robot's projection, look_ahead_m long, every waypoint_spacing_m, headings
  // along the route; *start_s_m gets the projection's arc length.
  std::vector<PathPose> CropRoute(const std::vector<Eigen::Vector2d>& route, const PathPose& robot,
                                  double* start_s_m) const;

  const Options& options() const { return options_; }

 private:
  explicit LocalPlanner(const Options& options) : options_(options) {}
  Options options_;
};

}  // namespace autopilot::planning
