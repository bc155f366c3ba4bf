#pragma once
// The mission report picture (`--report FILE.png`): the site's routable ways, buildings and
// obstacles (in sim), every route the mission drove on, the driven path (estimate; truth in
// sim), where the local planner avoided obstacles and where routes were blocked.
// Units and frames: ENU `map` frame, metres. Thread-safety: a pure function of its inputs;
// writes one file.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/mapping/route_graph.hpp"
#include "autopilot/sim/world.hpp"

namespace autopilot::sim {

struct MissionTrace {
  std::vector<std::vector<Eigen::Vector2d>> routes;  // first, then each re-route
  std::vector<Eigen::Vector2d> estimate;             // POSE_ESTIMATE, every 0.2 m
  std::vector<Eigen::Vector2d> truth;                // SIM_TRUTH (sim), every 0.2 m
  std::vector<Eigen::Vector2d> avoided;              // the plan slid or went round (OMPL)
  std::vector<Eigen::Vector2d> blocked;              // kBlocked: the edge was blocked here
  std::optional<Eigen::Vector2d> goal;
  std::string start_name;  // "" = "start"
  std::string goal_name;   // "" = "goal"
  // Every 0.5 s from the goal on: time since the goal went in (s), speed (m/s), clearance to
  // the nearest obstacle (m; < 0 where unknown: the robot has no world to measure it against).
  struct Sample {
    double t_s = 0.0;
    double speed_mps = 0.0;
    double clearance_m = -1.0;
  };
  std::vector<Sample> timeline;
};

// `world` may be null (the robot: no simulated world). The picture covers the routes and paths
// with a 15 m margin, at most max_side_px on its longer side, with a legend, a scale bar, a north
// arrow, the start and goal names, and under it the speed and clearance over time. An empty trace is InvalidArgument;
// an unwritable path is Internal.
core::Status WriteMissionReport(const std::string& path, const mapping::RouteGraph& graph,
                                const World* world, const MissionTrace& trace,
                                const std::string& caption, int max_side_px = 1400);

}  // namespace autopilot::sim
