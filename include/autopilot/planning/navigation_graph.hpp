#pragma once
// The navigation side of the task graph, thin shells around the cores (one file each:
// navigation_costmap.cpp, navigation_planner.cpp, navigation_controller.cpp,
// navigation_mission.cpp; their shared state in navigation_internal.hpp):
//   costmap (10 Hz): SCAN + MEGA_STATE IR + POSE_ESTIMATE -> mapping::LocalCostmap -> COSTMAP;
//   local_planner (10 Hz): route + pose + costmap -> planning::LocalPlanner;
//   local_planner also publishes LOCAL_PATH (odom frame) and runs the touching retry;
//   path_controller (50 Hz): the plan -> control::PathFollower -> CONTROL_COMMAND (the drive
//     gate clamps it to the safety supervisor's verdict), with control::DriveBehaviour's
//     heading alignment, IR guard, arc hold and backups;
//   mission (10 Hz): planning::Mission fed with the goal (once the estimate has converged), the
//     router's answers (mapping::Router over the site's OSM map), the planner's kBlocked (the
//     edge is blocked in the router and the route found again), the follower's arrival and the
//     supervisor's verdict (a refusal is a failsafe, RETURN_TO_START drives back to the start);
//     it publishes ROUTE and MISSION_STATE and ends the run when the mission ends.
// Navigation reads POSE_ESTIMATE only. In `autopilot sim` the mission's scoring line (distance
// driven, collisions, least clearance) is taken from SIM_TRUTH and a copy of the simulated
// world, never used to drive.
// Thread-safety: built at start-up; each step is called by its own task; the tasks share their
// state under one mutex. Deterministic on the virtual clock (the OMPL fallback is bounded by
// iterations, see local_planner.hpp).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "autopilot/config/app_config.hpp"
#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/drive_command_t.hpp"
#include "autopilot/mapping/routing_map.hpp"
#include "autopilot/pose_estimate_t.hpp"
#include "autopilot/sim/world.hpp"

namespace autopilot::planning {

// How a mission ended (Run() with a goal).
struct MissionSummary {
  bool arrived = false;
  bool returned = false;  // back at the start after a return to start (a low battery)
  // "mission=arrived distance_m=...", "mission=returned reason=battery_low ...",
  // "mission=failed reason=...".
  std::string line;
  std::string reason;  // why it failed or returned; "" when arrived
  double distance_m = 0.0;
  double time_s = 0.0;
  int collisions = 0;
  double min_clearance_m = -1.0;
  double goal_error_m = -1.0;  // sim: truth distance to the route's end (the start, returned)
  // Sim: the estimate's true position error while driving, at each SIM_TRUTH sample: a
  // histogram of kErrorBinM bins (the last one: everything beyond), and the episodes of an
  // estimate more than 2 m off for more than 5 s.
  static constexpr double kErrorBinM = 0.05;
  std::vector<std::int64_t> position_error_histogram;
  double position_error_max_m = 0.0;
  int wrong_lock_episodes = 0;
  int wrong_lock_flagged = 0;  // of them, those the estimator's integrity check flagged
  int integrity_alarms = 0;    // the check's alarms, and of them those raised
  int integrity_false_alarms = 0;  // with the estimate (before re-localising) within 2 m
  double Percentile(double q) const;  // of the histogram, m (bin upper edges); -1 when empty
};

struct NavigationLaunch {
  std::string goal;  // "lat,lon" or a place name of the site's map
  // Goals from the operator (RequestGoal, an authenticated LCM `goal`): the graph idles until
  // one comes, prints each mission's line on stdout when it ends and waits for the next; a new
  // goal replaces one being driven. The run does not end with a mission.
  bool goals_from_lcm = false;
  std::string report_png;                    // "" = no picture
  bool simulate = false;                     // score from SIM_TRUTH and the simulated world
  std::uint64_t seed = 1;                    // the simulated world's (for the scoring copy)
  std::vector<sim::PlacedBox> placed_boxes;  // the simulated world's extra obstacles
  // Where the robot knows it starts (a place of the site's map): told to the EKF when it has no
  // converged position navigation.start_pose_after_s after the start. "" = not known.
  std::string start_place;
  // > 0: a route (a re-route included) leaves at least this long per metre of it from when it
  // is planned, beyond navigation.mission_timeout_s (a campaign's timeout follows its route).
  double timeout_per_route_m_s = 0.0;
};

class NavigationGraph {
 public:
  // Registers COSTMAP, ROUTE, LOCAL_PATH, MISSION_STATE; POSE_ESTIMATE, INITIAL_POSE, SCAN,
  // MEGA_STATE, SAFETY_STATUS (and SIM_TRUTH in sim) must exist. `finished` is called once, from
  // the mission task, when the mission ends.
  static core::StatusOr<std::unique_ptr<NavigationGraph>> Create(
      const config::AppConfig& config, const NavigationLaunch& launch,
      core::ChannelRegistry* registry, const core::LatestChannel<autopilot::pose_estimate_t>* pose,
      core::LatestChannel<autopilot::drive_command_t>* control, std::function<void()> finished);
  ~NavigationGraph();

  core::TaskStep StepFor(const std::string& task);
  // The site's map the router uses (its places, its ENU frame); lives as long as the graph.
  const mapping::RoutingMap& routing() const;
  // Any thread: the next mission's goal (taken by the mission task at its next step).
  void RequestGoal(const std::string& goal);
  // Any thread: where the robot stands (a place or "lat,lon"), told to the EKF on INITIAL_POSE
  // by the mission task at its next step.
  void RequestPose(const std::string& where);
  // Any thread: the running mission ends (failed, "cancelled by the operator") and the car
  // stops; nothing when none runs.
  void RequestCancel();
  // After the run: the outcome (a run stopped before the mission ended is a failure), and the
  // report picture when asked for.
  MissionSummary Finish(core::TimeUs now_us);

 private:
  struct Impl;
  explicit NavigationGraph(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::planning
