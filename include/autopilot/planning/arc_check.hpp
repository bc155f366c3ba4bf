#pragma once
// The last check before a command leaves the controller: how far the car can drive along the
// arc it is steering now before its footprint touches an obstacle of the costmap. The local plan
// is collision-checked along its waypoints, but a pure-pursuit car cuts corners and a car that
// starts off its plan (a U-turn at the start, a plan that just changed) sweeps cells the plan
// never visits; this checks the swept arc itself, so the controller can brake before it.
//
// The footprint is the chassis rectangle about the rear axle (base_link): a cell costing
// kInscribed or kLethal under a point of its centreline (the costmap inflates by the half width,
// so such a point means the chassis's side touches), or kLethal under its outline. Unknown and
// off-grid cells are free (the lidar sees what matters; the IR and bumper cover the rest).
//
// Units and frames: SI, the costmap's frame; curvature 1/m, positive turning left, the same
// going backwards (the rear axle follows the same circle). Thread-safety: a pure function.
// Edges: a non-finite pose or curvature, or max_m <= 0, gives 0 (do not move).

#include <Eigen/Core>
#include <vector>

#include "autopilot/mapping/costmap.hpp"
#include "autopilot/planning/local_planner.hpp"

namespace autopilot::planning {

struct ChassisFootprint {
  double rear_m = 0.095;       // rear edge behind the rear axle
  double front_m = 0.355;      // front edge ahead of it
  double half_width_m = 0.17;  // the costmap's inscribed radius
};

// Distance along the arc (forward when `forward`, else backwards) to the first pose whose
// footprint touches an obstacle, checked every step_m; max_m when none does within max_m. A
// footprint already touching at the start (it was pushed there, or the costmap just learnt of
// it) may keep those contacts: the arc ends where more test points touch than at the start, so
// moving away is free and moving in is not.
double ArcFreeDistance(const mapping::Costmap2d& costmap, const PathPose& pose, double curvature,
                       double max_m, bool forward, const ChassisFootprint& footprint = {},
                       double step_m = 0.05);

// Distance from the footprint's front edge to the nearest lethal cell ahead of it within
// `band_m` either side of the footprint (where a walker a step away could enter the car's way),
// up to max_m; max_m when there is none. The controller slows by it (PathFollower's
// "proximity" limit). Cells behind the front edge do not count (a wall the car passes beside).
// Edges as ArcFreeDistance (a non-finite pose gives 0).
double ForwardClearance(const mapping::Costmap2d& costmap, const PathPose& pose, double band_m,
                        double max_m, const ChassisFootprint& footprint = {});
// The same for points in base_link (a scan, before the costmap has caught up with a walker).
double ForwardClearance(const std::vector<Eigen::Vector2d>& points_base, double band_m,
                        double max_m, const ChassisFootprint& footprint = {});

}  // namespace autopilot::planning
