#pragma once
// The navigation graph's shared state (NavigationGraph::Impl) and its helpers, for the files
// of its four task shells: navigation_costmap.cpp, navigation_planner.cpp,
// navigation_controller.cpp, navigation_mission.cpp (and navigation_graph.cpp, the wiring).
// Private to src/planning/node.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <mutex>
#include <optional>
#include <random>
#include <utility>
#include <vector>

#include "autopilot/config/channels.hpp"
#include "autopilot/control/drive_behaviour.hpp"
#include "autopilot/control/path_follower.hpp"
#include "autopilot/costmap_t.hpp"
#include "autopilot/estimation/odom_frame.hpp"
#include "autopilot/gnss_fix_t.hpp"
#include "autopilot/initial_pose_t.hpp"
#include "autopilot/local_path_t.hpp"
#include "autopilot/mapping/building_outlines.hpp"
#include "autopilot/mapping/costmap_message.hpp"
#include "autopilot/mapping/local_costmap.hpp"
#include "autopilot/mapping/osm_map.hpp"
#include "autopilot/mapping/places.hpp"
#include "autopilot/mapping/route_clearance.hpp"
#include "autopilot/mapping/route_graph.hpp"
#include "autopilot/mapping/route_tool.hpp"
#include "autopilot/mapping/router.hpp"
#include "autopilot/mapping/routing_map.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/mission_state_t.hpp"
#include "autopilot/perception/camera_frames.hpp"
#include "autopilot/perception/depth_obstacles.hpp"
#include "autopilot/planning/arc_check.hpp"
#include "autopilot/planning/local_planner.hpp"
#include "autopilot/planning/mission.hpp"
#include "autopilot/planning/navigation_graph.hpp"
#include "autopilot/planning/path_smoothing.hpp"
#include "autopilot/route_t.hpp"
#include "autopilot/safety_status_t.hpp"
#include "autopilot/scan_t.hpp"
#include "autopilot/sim/clearance.hpp"
#include "autopilot/sim/mission_report.hpp"
#include "autopilot/sim/site.hpp"
#include "autopilot/sim_truth_t.hpp"
#include "autopilot/telemetry/lcm_encoder.hpp"

namespace autopilot::planning {

using namespace autopilot::config;

using Vec2 = Eigen::Vector2d;

// Wall-clock execution times of a task's steps, for the figures printed at the end (stderr
// only: the log stays a function of the seed).
struct StepTimes {
  std::vector<double> us;
  template <class F>
  void Time(F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    us.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  std::string Summary(const char* name) {
    if (us.empty()) return std::string(name) + ": no steps";
    std::vector<double> v = us;
    std::sort(v.begin(), v.end());
    const auto q = [&](double p) {
      return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
    };
    char b[160];
    std::snprintf(b, sizeof(b), "%s: %zu steps, exec p50 %.0f us, p99 %.0f us, max %.0f us", name,
                  v.size(), q(0.5), q(0.99), v.back());
    return b;
  }
};

struct TimedPose {
  core::TimeUs t_us = 0;
  mapping::Pose2d pose;
};

// base_link in the odom frame (continuous; the costmap, local plan and control) and in the map
// frame (GNSS-fused; the route and the goal), from one estimate.
inline mapping::Pose2d OdomPose(const autopilot::pose_estimate_t& e) {
  return {e.odom_x_m, e.odom_y_m, e.odom_yaw_rad};
}
inline estimation::OdomPose AsOdomPose(const mapping::Pose2d& p) {
  return {p.x_m, p.y_m, p.yaw_rad};
}

// The camera's points on the ground (base_link x, y of point i by `base_xy(i)`) in the odom
// frame, with the odom pose `at` of their frame.
template <class BaseXy>
inline std::vector<Eigen::Vector2d> BaseToOdom(const mapping::Pose2d& at, std::size_t n,
                                               BaseXy base_xy) {
  const double c = std::cos(at.yaw_rad), s = std::sin(at.yaw_rad);
  std::vector<Eigen::Vector2d> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto [x, y] = base_xy(i);
    out.emplace_back(at.x_m + c * x - s * y, at.y_m + s * x + c * y);
  }
  return out;
}

// A map-frame point into the odom frame of the same estimate.
inline Vec2 MapToOdom(const autopilot::pose_estimate_t& e, const Vec2& p) {
  const estimation::Point2 q =
      estimation::TransferPoint({e.x_m, e.y_m, e.yaw_rad}, AsOdomPose(OdomPose(e)), {p.x(), p.y()});
  return {q.x_m, q.y_m};
}

// Map-frame points into the odom frame of the same estimate.
inline std::vector<Vec2> MapToOdom(const autopilot::pose_estimate_t& e,
                                   const std::vector<Vec2>& pts) {
  std::vector<Vec2> out;
  out.reserve(pts.size());
  for (const Vec2& p : pts) out.push_back(MapToOdom(e, p));
  return out;
}

// A polyline into a message's x_m / y_m / num_points; true when it is a path (two points).
template <class M>
inline bool FillPoints(const std::vector<Vec2>& line, M* m) {
  for (const Vec2& p : line) {
    m->x_m.push_back(p.x());
    m->y_m.push_back(p.y());
  }
  m->num_points = static_cast<std::int32_t>(m->x_m.size());
  return m->num_points >= 2;
}

struct NavigationGraph::Impl {
  NavigationConfig config;
  NavigationLaunch launch;
  std::function<void()> finished_callback;
  std::unique_ptr<mapping::RoutingMap> routing;
  std::optional<mapping::LocalCostmap> costmap;
  std::optional<planning::LocalPlanner> planner;
  std::optional<control::PathFollower> follower;
  std::optional<control::DriveBehaviour> behaviour;  // recoveries (controller and planner, mu)
  std::optional<planning::Mission> mission;
  std::optional<mapping::WallClearance> wall_clearance;  // navigation.route_wall_clearance_m
  std::optional<sim::Clearance> clearance;
  VehicleConfig vehicle;                        // [vehicle]
  planning::ChassisFootprint chassis;           // its footprint, for the arc checks
  std::array<mapping::IrReading, 3> ir_mounts;  // its IR rangers (range_m per reading)
  bool pedestrians_yield = false;
  double yield_margin_m = 0.4;
  double pass_margin_m = 0.0;

  const core::LatestChannel<autopilot::pose_estimate_t>* pose = nullptr;
  const core::LatestChannel<autopilot::scan_t>* scan = nullptr;
  const core::LatestChannel<autopilot::mega_state_t>* mega = nullptr;
  const core::LatestChannel<autopilot::safety_status_t>* safety = nullptr;
  const core::LatestChannel<autopilot::sim_truth_t>* truth = nullptr;
  const core::LatestChannel<autopilot::gnss_fix_t>* gnss = nullptr;    // optional: its detail
  const core::LatestChannel<perception::DepthFrame>* depth = nullptr;  // camera.depth
  std::optional<perception::DepthObstacles> depth_obstacles;
  std::int64_t depth_seq = -1;
  std::int64_t depth_frames = 0, depth_points = 0;
  const core::LatestChannel<perception::RoadBoundary>* road_boundary =
      nullptr;  // camera.road_obstacles
  std::int64_t road_boundary_seq = -1;
  std::int64_t road_boundaries = 0, road_boundary_points = 0;
  core::LatestChannel<autopilot::drive_command_t>* control = nullptr;
  core::LatestChannel<autopilot::costmap_t>* costmap_out = nullptr;
  core::LatestChannel<autopilot::route_t>* route_out = nullptr;
  core::LatestChannel<autopilot::local_path_t>* local_path_out = nullptr;
  core::LatestChannel<autopilot::mission_state_t>* mission_state_out = nullptr;
  core::LatestChannel<autopilot::initial_pose_t>* initial_pose_out = nullptr;

  // Shared between the tasks.
  std::mutex mu;
  std::shared_ptr<const mapping::Costmap2d> latest_costmap;
  // What is on the arc ahead, per costmap: where it is along the odometer (odometer_m + the
  // arc's free distance) and how fast it closes in (a walker coming towards the car).
  std::uint64_t costmap_seq = 0;      // counts the costmaps (under mu)
  std::uint64_t arc_costmap_seq = 0;  // the one the arc was last tracked on
  double arc_steering_rad = 0.0;      // the steering it was tracked with
  double arc_obstacle_at_m = -1.0;    // < 0: nothing on the arc
  core::TimeUs arc_obstacle_t_us = 0;
  double arc_closing_mps = 0.0;
  // The newest scan's forward clearance and the closing speed of what it sees (controller).
  std::int64_t proximity_seq = -1;
  std::vector<Eigen::Vector2d> proximity_points;  // the scan in base_link
  double scan_clearance_m = std::numeric_limits<double>::infinity();
  core::TimeUs scan_clearance_t_us = 0;
  double scan_closing_mps = 0.0;
  std::deque<TimedPose> pose_history;  // the controller's odom poses, for scan times
  bool driving = false;
  std::vector<Vec2> route;  // the route being driven, map frame
  double route_length_m = 0.0;
  std::uint64_t route_id = 0;
  std::string route_goal;  // the goal the route leads to ("start" while returning)
  bool new_plan = false;
  std::vector<Vec2> plan;  // odom frame
  bool plan_reaches_goal = false;
  double plan_free_m = std::numeric_limits<double>::infinity();
  double plan_odometer_m = 0.0;
  double odometer_m = 0.0;
  core::TimeUs blocked_since_us = -1;
  double blocked_at_s_m = -1.0;
  bool blocked_pending = false;
  bool arrived_pending = false;
  double progress_s_m = 0.0;  // route arc length of the robot's projection (last plan)
  // The no-progress watchdog: the furthest progress and when it was last 0.5 m further.
  double progress_mark_s_m = 0.0;
  core::TimeUs progress_mark_us = -1;
  bool mission_started = false;  // the goal went in

  std::optional<std::string> pending_goal;  // RequestGoal's, under mu
  std::optional<std::string> pending_pose;  // RequestPose's, under mu
  bool pending_cancel = false;              // RequestCancel's, under mu
  bool awaiting_goal = false;               // served, no goal yet: the car holds still
  // Mission task only.
  std::string current_goal;  // "" while idle between operator goals
  std::optional<std::pair<double, double>> goal_latlon;
  std::optional<Vec2> start_xy;   // map frame, where the mission's goal went in
  std::optional<Vec2> return_xy;  // set by a return to start: the route's goal instead
  std::string goal_error;
  bool goal_sent = false;
  bool done = false;
  core::TimeUs start_us = -1;
  double timeout_s = 0.0;  // the mission's, from start_us (grown by long re-routes)
  core::TimeUs first_step_us = -1;  // the mission task's first step: the robot's start
  bool start_pose_told = false;     // the start place went to the EKF
  std::string waiting;              // why the goal has not gone in yet (MISSION_STATE)
  MissionSummary summary;
  std::int64_t scan_seq = -1;
  std::int64_t truth_seq = -1;
  std::optional<autopilot::sim_truth_t> last_truth;
  bool last_collided = false;
  core::TimeUs off_since_us = -1;  // the estimate more than 2 m off since (ScorePosition)
  bool off_counted = false;        // ... and that episode counted
  bool off_flagged = false;        // ... and the integrity check flagged it
  bool integrity_alarm = false;    // the last estimate's status was an integrity alarm
  double last_error_m = 0.0;       // the estimate's true error at the last truth sample
  std::vector<Vec2> first_route;
  sim::MissionTrace trace;
  double last_clearance_m = -1.0;     // sim: the truth's clearance at the last truth sample
  core::TimeUs next_sample_us = -1;   // the trace's next timeline sample
  // Controller task only.
  core::TimeUs last_control_us = -1;
  std::optional<Vec2> last_pose_xy;
  std::string last_limit;
  double last_steering_rad = 0.0;
  StepTimes costmap_times, planner_times, controller_times, mission_times;
  // Planner task statistics.
  int plans = 0, slid = 0, ompl = 0, blocked = 0, plan_errors = 0;

  std::optional<autopilot::pose_estimate_t> Estimate(core::TimeUs now_us) const {
    const auto e = pose->Latest();
    if (!e || !e->header.valid) return std::nullopt;
    if (now_us - e->header.publish_time_us > core::FromSeconds(0.2)) return std::nullopt;
    return e->payload;
  }

  // The odom pose nearest t_us among the controller's last second of them; `fallback` if none.
  mapping::Pose2d OdomPoseAt(core::TimeUs t_us, const mapping::Pose2d& fallback) {
    std::lock_guard<std::mutex> lock(mu);
    mapping::Pose2d at = fallback;
    core::TimeUs best = std::numeric_limits<core::TimeUs>::max();
    for (const TimedPose& p : pose_history) {
      const core::TimeUs d = std::abs(p.t_us - t_us);
      if (d < best) {
        best = d;
        at = p.pose;
      }
    }
    return at;
  }
  void CostmapStep(core::TaskContext& ctx);
  void PlannerStep(core::TaskContext& ctx);
  void ControllerStep(core::TaskContext& ctx);
  void TrackArcObstacle(core::TimeUs now_us, double arc_free_m);
  double ProximityClearance(core::TimeUs now_us, const planning::PathPose& odom, double speed_mps);
  double NearestIrM() const;
  void AlignStep(double dt_s, autopilot::drive_command_t* cmd);
  void BackupStep(core::TimeUs now_us, const planning::PathPose& odom,
                  autopilot::drive_command_t* cmd);
  void NoteBackup(core::TimeUs now_us, const std::string& why) const;
  // ROUTE (under mu), LOCAL_PATH (under mu) and MISSION_STATE: what the tasks decided, logged.
  void PublishRoute(core::TimeUs now_us);
  void PublishLocalPath(core::TimeUs now_us, const planning::LocalPlan* p, const char* status);
  void PublishMissionState(core::TimeUs now_us);
  void MissionStep(core::TaskContext& ctx);
  void WatchProgress(core::TimeUs now_us, double length_m);  // under mu
  // INITIAL_POSE: the robot stands at `where` (a place, on the way nearest it; or "lat,lon").
  void TellPose(const std::string& where, const std::string& source, core::TimeUs now_us);
  void StartMission(const std::string& goal, core::TimeUs now_us);
  // Why the goal cannot go in now: no usable estimate (with the GNSS fix's state) or the
  // supervisor's refusal.
  std::string WhyNotStarted(core::TimeUs now_us, bool have_estimate) const;
  void Act(const planning::MissionOutput& out, core::TimeUs now_us);
  bool Route(core::TimeUs now_us, std::string* why);
  // `returned`: back at the start after a return to start (reason: why), not arrived.
  void Finish(bool arrived, const std::string& reason, core::TimeUs now_us, bool returned = false);
  void Score(core::TimeUs now_us);
  void ScorePosition(const autopilot::sim_truth_t& s, core::TimeUs truth_us, core::TimeUs now_us);
};

}  // namespace autopilot::planning
