// The four navigation tasks (costmap, local_planner, path_controller, mission) driven through
// their channels, as the runner drives them: inputs published on POSE_ESTIMATE, SCAN,
// MEGA_STATE and SAFETY_STATUS, each task's step called on a virtual clock, its outputs read
// from COSTMAP, ROUTE, LOCAL_PATH, MISSION_STATE and CONTROL_COMMAND. The site is the bundled
// campus (config/sim.toml); the robot stands on the road at Hale Library, facing along its
// route to Main Building.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "../support/sim_config.hpp"
#include "autopilot/config/app_config.hpp"
#include "autopilot/config/channels.hpp"
#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/costmap_t.hpp"
#include "autopilot/drive_command_t.hpp"
#include "autopilot/gnss_fix_t.hpp"
#include "autopilot/initial_pose_t.hpp"
#include "autopilot/local_path_t.hpp"
#include "autopilot/mapping/routing_map.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/mission_state_t.hpp"
#include "autopilot/planning/navigation_graph.hpp"
#include "autopilot/pose_estimate_t.hpp"
#include "autopilot/route_t.hpp"
#include "autopilot/safety_status_t.hpp"
#include "autopilot/scan_t.hpp"
#include "autopilot/sim/site.hpp"
#include "autopilot/telemetry/lcm_encoder.hpp"

namespace autopilot::planning {

using namespace autopilot::config;

namespace {

struct Pose {
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
};

// The pose `along_m` along the road route from Hale Library to Main Building (map frame).
Pose RoutePose(const AppConfig& config, double along_m) {
  auto site = sim::LoadSite(config.site_path);
  EXPECT_TRUE(site.ok()) << site.status().ToString();
  auto routing = mapping::LoadRoutingMap(
      site->map_path, {site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m},
      site->route);
  EXPECT_TRUE(routing.ok()) << routing.status().ToString();
  mapping::RoutingMap& r = **routing;
  const auto from = mapping::ResolveGoal(*r.places, "Hale Library");
  const auto to = mapping::ResolveGoal(*r.places, "Main Building");
  auto a = r.router->Snap(from->first, from->second);
  auto b = r.router->Snap(to->first, to->second);
  auto route = r.router->FindRoute(*a, *b);
  EXPECT_TRUE(route.ok()) << route.status().ToString();
  const std::vector<Eigen::Vector2d> xy = mapping::RouteXy(*route);
  Eigen::Vector2d p, dir;
  mapping::PointAtArc(xy, along_m, &p, &dir);
  return {p.x(), p.y(), std::atan2(dir.y(), dir.x())};
}

class NavigationNodesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    NavigationLaunch launch;
    launch.goal = "Main Building";
    Build(launch);
  }
  // The graph for `launch`, on a fresh registry with its input channels.
  void Build(const NavigationLaunch& launch) {
    steps_.clear();
    graph_.reset();
    auto config = testing::LoadSimConfig();
    ASSERT_TRUE(config.ok()) << config.status().ToString();
    config_ = std::move(config).value();
    start_ = RoutePose(config_, 1.0);
    at_ = start_;
    registry_ = std::make_unique<core::ChannelRegistry>(clock_);
    pose_ = &registry_->AddLatest<autopilot::pose_estimate_t>(
        ChannelSpecOf(kPoseEstimate), telemetry::LcmEncoder<autopilot::pose_estimate_t>());
    scan_ = &registry_->AddLatest<autopilot::scan_t>(ChannelSpecOf(kScan),
                                                     telemetry::LcmEncoder<autopilot::scan_t>());
    mega_ = &registry_->AddLatest<autopilot::mega_state_t>(
        ChannelSpecOf(kMegaState), telemetry::LcmEncoder<autopilot::mega_state_t>());
    safety_ = &registry_->AddLatest<autopilot::safety_status_t>(
        ChannelSpecOf(kSafetyStatus), telemetry::LcmEncoder<autopilot::safety_status_t>());
    control_ = &registry_->AddLatest<autopilot::drive_command_t>(
        ChannelSpecOf(kControlCommand), telemetry::LcmEncoder<autopilot::drive_command_t>());
    // The EKF node's input (the estimation graph registers it on the robot).
    told_ = &registry_->AddLatest<autopilot::initial_pose_t>(
        ChannelSpecOf(kInitialPose), telemetry::LcmEncoder<autopilot::initial_pose_t>());
    gnss_ = &registry_->AddLatest<autopilot::gnss_fix_t>(
        ChannelSpecOf(kGnssFix), telemetry::LcmEncoder<autopilot::gnss_fix_t>());
    auto graph = NavigationGraph::Create(config_, launch, registry_.get(), pose_, control_,
                                         [this] { ++finished_; });
    ASSERT_TRUE(graph.ok()) << graph.status().ToString();
    graph_ = std::move(graph).value();
    for (const char* task : {kCostmapTask, kLocalPlannerTask, kPathControllerTask, kMissionTask}) {
      steps_.push_back(graph_->StepFor(task));
      ASSERT_TRUE(steps_.back()) << task;
    }
    costmap_ = registry_->FindLatest<autopilot::costmap_t>(kCostmap);
    route_ = registry_->FindLatest<autopilot::route_t>(kRoute);
    local_path_ = registry_->FindLatest<autopilot::local_path_t>(kLocalPath);
    mission_ = registry_->FindLatest<autopilot::mission_state_t>(kMissionState);
    ASSERT_TRUE(costmap_ && route_ && local_path_ && mission_);
  }

  // The estimate: converged at `at_` (map), odom = map.
  void PublishPose(double speed_mps = 0.0) {
    autopilot::pose_estimate_t e{};
    e.x_m = at_.x_m;
    e.y_m = at_.y_m;
    e.yaw_rad = at_.yaw_rad;
    e.odom_x_m = at_.x_m;
    e.odom_y_m = at_.y_m;
    e.odom_yaw_rad = at_.yaw_rad;
    e.speed_mps = static_cast<float>(speed_mps);
    e.position_std_m = 0.1f;
    e.position_initialised = e.heading_initialised = e.converged = true;
    e.status = "converged";
    pose_->Publish(clock_.NowUs(), e);
  }
  // A scan with one return per degree at `range_m` (0: no returns at all).
  void PublishScan(double range_m) {
    autopilot::scan_t s{};
    s.complete = true;
    s.scan_frequency_hz = 7.0f;
    for (int i = 0; i < 360; ++i) {
      s.angle_rad.push_back(static_cast<float>((i - 180) * M_PI / 180.0));
      s.range_m.push_back(static_cast<float>(range_m));
      s.time_offset_us.push_back(i * 400);
    }
    s.num_samples = 360;
    scan_->Publish(clock_.NowUs(), s);
  }
  void PublishSafety(bool allowed, bool return_to_start = false) {
    autopilot::safety_status_t v{};
    v.drive_allowed = allowed;
    v.armed = true;
    v.speed_limit_mps = allowed ? 1.5f : 0.0f;
    v.reason = allowed ? "" : "EKF position std 3.2 m > 3.0 m";
    v.action = allowed ? (return_to_start ? "RETURN_TO_START" : "NONE") : "WAIT";
    v.return_to_start = return_to_start;
    if (return_to_start) {
      v.return_fault = "BATTERY_LOW";
      v.faults = {"BATTERY_LOW"};
      v.num_faults = 1;
    }
    safety_->Publish(clock_.NowUs(), v);
  }
  void PublishMega() {
    autopilot::mega_state_t m{};
    for (float& r : m.ir_range_m) r = -1.0f;
    mega_->Publish(clock_.NowUs(), m);
  }
  // One 10 Hz tick: the inputs fresh, then the tasks in the table's priority order (controller
  // 65, costmap 35, planner 30, mission 20) at this instant; the controller also runs 50 Hz.
  void Tick(bool allowed, bool return_to_start = false) {
    for (int k = 0; k < 5; ++k) {
      clock_.AdvanceTo(clock_.NowUs() + 20'000);
      PublishPose();
      PublishMega();
      if (k == 0) PublishScan(6.0);
      PublishSafety(allowed, return_to_start);
      Run(2);  // path_controller
      if (k == 0) {
        Run(0);  // costmap
        Run(1);  // local_planner
        Run(3);  // mission
      }
    }
  }
  void Run(std::size_t i) {
    core::TaskContext ctx;
    ctx.now_us = clock_.NowUs();
    ctx.release_us = ctx.now_us;
    steps_[i](ctx);
  }
  std::string MissionState() const {
    const auto m = mission_->Latest();
    return m ? m->payload.state : "";
  }

  core::VirtualClock clock_{1'000'000};
  AppConfig config_;
  Pose start_;  // where the goal goes in
  Pose at_;     // where the estimate says the robot is
  std::unique_ptr<core::ChannelRegistry> registry_;
  core::LatestChannel<autopilot::pose_estimate_t>* pose_ = nullptr;
  core::LatestChannel<autopilot::scan_t>* scan_ = nullptr;
  core::LatestChannel<autopilot::mega_state_t>* mega_ = nullptr;
  core::LatestChannel<autopilot::safety_status_t>* safety_ = nullptr;
  core::LatestChannel<autopilot::drive_command_t>* control_ = nullptr;
  const core::LatestChannel<autopilot::initial_pose_t>* told_ = nullptr;
  const core::LatestChannel<autopilot::costmap_t>* costmap_ = nullptr;
  const core::LatestChannel<autopilot::route_t>* route_ = nullptr;
  const core::LatestChannel<autopilot::local_path_t>* local_path_ = nullptr;
  const core::LatestChannel<autopilot::mission_state_t>* mission_ = nullptr;
  std::unique_ptr<NavigationGraph> graph_;
  std::vector<core::TaskStep> steps_;
  int finished_ = 0;
  core::LatestChannel<autopilot::gnss_fix_t>* gnss_ = nullptr;
};

TEST_F(NavigationNodesTest, CostmapNodeMapsTheScanAroundTheOdomPose) {
  clock_.AdvanceTo(2'000'000);
  PublishPose();
  PublishMega();
  PublishScan(2.0);  // a ring of returns 2 m from the lidar
  Run(0);
  const auto c = costmap_->Latest();
  ASSERT_TRUE(c);
  ASSERT_TRUE(c->header.valid);
  const autopilot::costmap_t& m = c->payload;
  // The cell 2 m (plus the lidar's mount) ahead of the odom pose is lethal; the pose's own is
  // free.
  const auto cell = [&](double x, double y) {
    const int col = static_cast<int>((x - m.origin_x_m) / m.resolution_m);
    const int row = static_cast<int>((y - m.origin_y_m) / m.resolution_m);
    return m.cells[static_cast<std::size_t>(row * m.width + col)];
  };
  const double ahead = 2.0 + config_.vehicle.lidar_x_m;
  int lethal = 0;
  for (double d = ahead - 0.1; d <= ahead + 0.1; d += 0.02) {
    lethal += cell(start_.x_m + d * std::cos(start_.yaw_rad),
                   start_.y_m + d * std::sin(start_.yaw_rad)) == 254;
  }
  EXPECT_GT(lethal, 0);
  EXPECT_LT(cell(start_.x_m, start_.y_m), 253);  // neither inscribed nor lethal
}

TEST_F(NavigationNodesTest, MissionRoutesPlannerPlansControllerDrives) {
  // Before the first tick nothing is published; the controller holds still waiting.
  Tick(true);
  ASSERT_TRUE(route_->Latest());
  const autopilot::route_t& r = route_->Latest()->payload;
  EXPECT_TRUE(route_->Latest()->header.valid);
  EXPECT_EQ(r.goal, "Main Building");
  EXPECT_GT(r.length_m, 40.0f);                  // ~57 m by road
  EXPECT_NEAR(r.x_m.front(), start_.x_m, 1e-6);  // the robot's own position first
  EXPECT_EQ(MissionState(), "driving");
  Tick(true);
  const auto p = local_path_->Latest();
  ASSERT_TRUE(p);
  EXPECT_TRUE(p->header.valid);
  EXPECT_EQ(p->payload.status, "follow_route");  // 6 m all round: nothing in the way
  EXPECT_EQ(p->payload.route_id, r.route_id);
  EXPECT_GE(p->payload.num_points, 2);
  const auto c = control_->Latest();
  ASSERT_TRUE(c);
  EXPECT_TRUE(c->payload.enabled);
  EXPECT_GT(c->payload.speed_mps, 0.0f);  // accelerating along the plan
  EXPECT_EQ(finished_, 0);
}

TEST_F(NavigationNodesTest, ARefusalIsAFailsafeItsClearRoutesAgainAndOneThatLastsFails) {
  Tick(true);
  ASSERT_EQ(MissionState(), "driving");
  const std::int64_t first_route = route_->Latest()->payload.route_id;
  Tick(false);
  EXPECT_EQ(MissionState(), "failsafe");
  EXPECT_FALSE(mission_->Latest()->payload.driving);
  EXPECT_EQ(control_->Latest()->payload.speed_mps, 0.0f);
  Tick(true);  // cleared: routed again from where the robot is
  EXPECT_EQ(MissionState(), "driving");
  EXPECT_GT(route_->Latest()->payload.route_id, first_route);
  // Refused for longer than navigation.failsafe_timeout_s: the mission fails, with the reason.
  const int ticks = static_cast<int>(config_.navigation.failsafe_timeout_s * 10.0) + 2;
  for (int i = 0; i < ticks && finished_ == 0; ++i) Tick(false);
  EXPECT_EQ(finished_, 1);
  EXPECT_EQ(MissionState(), "failed");
  const MissionSummary s = graph_->Finish(clock_.NowUs());
  EXPECT_FALSE(s.arrived);
  EXPECT_NE(s.line.find("failsafe: EKF position std 3.2 m > 3.0 m"), std::string::npos) << s.line;
}

TEST_F(NavigationNodesTest, ReturnToStartRoutesBackToWhereTheGoalWentIn) {
  Tick(true);
  ASSERT_EQ(MissionState(), "driving");
  at_ = RoutePose(config_, 20.0);  // on the way, 19 m further
  Tick(true);
  Tick(true, /*return_to_start=*/true);
  const auto m = mission_->Latest();
  ASSERT_TRUE(m);
  EXPECT_TRUE(m->payload.returning);
  EXPECT_EQ(m->payload.return_reason, "battery_low");
  EXPECT_EQ(m->payload.goal, "start");
  const autopilot::route_t& r = route_->Latest()->payload;
  EXPECT_EQ(r.goal, "start");
  // From where the robot is back to where the goal went in (the road snaps it).
  EXPECT_NEAR(r.x_m.front(), at_.x_m, 1e-6);
  EXPECT_LT(std::hypot(r.x_m.back() - start_.x_m, r.y_m.back() - start_.y_m), 1.0);
  EXPECT_GT(r.length_m, 15.0f);
}

// The supervisor's return to the start in the very step the controller arrives at the goal:
// that arrival belongs to the route it was reached on, and the return drives back rather than
// ending at once 15 m from the start (Montgomery College, seed 53 #3 under battery_low).
TEST_F(NavigationNodesTest, AnArrivalOnTheOldRouteDoesNotEndTheReturnToStart) {
  Tick(true);
  ASSERT_EQ(MissionState(), "driving");
  const autopilot::route_t& r = route_->Latest()->payload;
  at_.x_m = r.x_m.back();  // stopped at the goal
  at_.y_m = r.y_m.back();
  Tick(true, /*return_to_start=*/true);
  for (int i = 0; i < 5; ++i) Tick(true, true);
  const auto m = mission_->Latest();
  ASSERT_TRUE(m);
  EXPECT_TRUE(m->payload.returning);
  EXPECT_EQ(m->payload.state, "driving");
  EXPECT_EQ(route_->Latest()->payload.goal, "start");
  EXPECT_EQ(finished_, 0);
}

// A start where GNSS gives no position: the mission node tells the EKF the known start place
// (on the way nearest it) once navigation.start_pose_after_s has passed without a converged
// estimate, once; the operator's pose command is told at once, a lat,lon as given.
TEST_F(NavigationNodesTest, MissionNodeTellsTheStartPlaceWhenNothingElseLocalises) {
  NavigationLaunch launch;
  launch.goal = "Main Building";
  launch.start_place = "Main Gate";
  Build(launch);
  const double after_s = config_.navigation.start_pose_after_s;
  ASSERT_GT(after_s, 1.0);
  // No POSE_ESTIMATE at all: the mission waits.
  const auto step = [&] {
    clock_.AdvanceTo(clock_.NowUs() + 100'000);
    PublishSafety(false);
    Run(3);
  };
  for (double t = 0.0; t < after_s - 0.2; t += 0.1) step();
  EXPECT_FALSE(told_->Latest()) << "told before start_pose_after_s";
  for (int i = 0; i < 5; ++i) step();
  const auto told = told_->Latest();
  ASSERT_TRUE(told);
  EXPECT_NE(told->payload.source.find("start place: Main Gate"), std::string::npos)
      << told->payload.source;
  EXPECT_FLOAT_EQ(told->payload.position_stddev_m,
                  static_cast<float>(config_.navigation.start_pose_stddev_m));
  EXPECT_FALSE(told->payload.has_yaw);
  // On the route graph, near the place.
  auto site = sim::LoadSite(config_.site_path);
  ASSERT_TRUE(site.ok());
  auto routing = mapping::LoadRoutingMap(
      site->map_path, {site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m},
      site->route);
  ASSERT_TRUE(routing.ok());
  auto gate = mapping::ResolveGoal(*(*routing)->places, "Main Gate");
  ASSERT_TRUE(gate.ok());
  auto snapped = (*routing)->router->Snap(gate->first, gate->second);
  ASSERT_TRUE(snapped.ok());
  EXPECT_NEAR(told->payload.x_m, snapped->x_m, 1e-6);
  EXPECT_NEAR(told->payload.y_m, snapped->y_m, 1e-6);
  // Once only.
  for (int i = 0; i < 50; ++i) step();
  EXPECT_EQ(told_->Latest()->header.seq, told->header.seq);

  // The operator's pose, a lat,lon: told at the next step, where it says.
  double x = 0.0, y = 0.0;
  (*routing)->router->ToXy(site->origin.lat_deg + 1e-4, site->origin.lon_deg, &x, &y);
  char where[64];
  std::snprintf(where, sizeof(where), "%.7f,%.7f", site->origin.lat_deg + 1e-4,
                site->origin.lon_deg);
  graph_->RequestPose(where);
  step();
  const auto op = told_->Latest();
  ASSERT_TRUE(op);
  EXPECT_GT(op->header.seq, told->header.seq);
  EXPECT_NE(op->payload.source.find("operator"), std::string::npos) << op->payload.source;
  EXPECT_NEAR(op->payload.x_m, x, 0.05);
  EXPECT_NEAR(op->payload.y_m, y, 0.05);
}

// Where no fix passes the EKF's gate and no start place is known, the mission says why at once
// (MISSION_STATE.waiting: the estimate's status, the fix's satellites and HDOP) and fails with
// that reason after navigation.start_timeout_s instead of waiting for its timeout.
TEST_F(NavigationNodesTest, AMissionThatCannotStartSaysWhyAndFailsAtTheStartTimeout) {
  NavigationLaunch launch;
  launch.goal = "Main Building";
  Build(launch);
  const double timeout_s = config_.navigation.start_timeout_s;
  ASSERT_GT(timeout_s, 2.0);
  ASSERT_LT(timeout_s, config_.navigation.mission_timeout_s);
  int step = 0;
  const auto tick = [&] {
    clock_.AdvanceTo(clock_.NowUs() + 100'000);
    autopilot::pose_estimate_t e{};
    e.status = "no position yet: no GNSS fix passed the quality gate";
    pose_->Publish(clock_.NowUs(), e, false);
    if (step++ % 2 == 0) {
      autopilot::gnss_fix_t f{};
      f.has_fix = true;
      f.sats_used = 5;
      f.hdop = 6.5f;
      gnss_->Publish(clock_.NowUs(), f);
    }
    PublishSafety(false);
    Run(3);
  };
  for (int i = 0; i < 10; ++i) tick();
  const auto m = mission_->Latest();
  ASSERT_TRUE(m);
  EXPECT_EQ(m->payload.state, "idle");
  EXPECT_NE(m->payload.waiting.find("no position: no position yet: no GNSS fix passed"),
            std::string::npos)
      << m->payload.waiting;
  EXPECT_NE(m->payload.waiting.find("(GNSS: 5 satellites, HDOP 6.5)"), std::string::npos)
      << m->payload.waiting;
  EXPECT_NE(m->payload.waiting.find("no start place known"), std::string::npos)
      << m->payload.waiting;
  while (finished_ == 0 && clock_.NowUs() < core::FromSeconds(timeout_s + 5.0)) tick();
  EXPECT_EQ(finished_, 1);
  EXPECT_NEAR(core::ToSeconds(clock_.NowUs()) - 1.1, timeout_s, 0.15);  // from its first step
  const MissionSummary s = graph_->Finish(clock_.NowUs());
  EXPECT_FALSE(s.arrived);
  EXPECT_NE(s.line.find("cannot start in " + std::to_string(static_cast<int>(timeout_s)) +
                        " s: no position"),
            std::string::npos)
      << s.line;
  EXPECT_TRUE(mission_->Latest()->payload.waiting.empty());
}

}  // namespace
}  // namespace autopilot::planning
