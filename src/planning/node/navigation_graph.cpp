#include "navigation_internal.hpp"

namespace autopilot::planning {

using namespace autopilot::config;

NavigationGraph::NavigationGraph(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
NavigationGraph::~NavigationGraph() = default;

core::StatusOr<std::unique_ptr<NavigationGraph>> NavigationGraph::Create(
    const AppConfig& config, const NavigationLaunch& launch, core::ChannelRegistry* registry,
    const core::LatestChannel<autopilot::pose_estimate_t>* pose,
    core::LatestChannel<autopilot::drive_command_t>* control, std::function<void()> finished) {
  auto g = std::make_unique<Impl>();
  g->config = config.navigation;
  g->launch = launch;
  g->finished_callback = std::move(finished);
  g->vehicle = config.vehicle;
  g->chassis = {config.vehicle.rear_overhang_m, config.vehicle.front_m(),
                0.5 * config.vehicle.width_m};
  const std::array<sim::IrMount, 3> ir = config.vehicle.ir_mounts();
  for (std::size_t i = 0; i < ir.size(); ++i)
    g->ir_mounts[i] = {0.0, ir[i].x_m, ir[i].y_m, ir[i].yaw_rad, config.vehicle.ir_z_m};
  g->pedestrians_yield = config.sim.pedestrians_yield;
  g->yield_margin_m = config.sim.pedestrian_yield_margin_m;
  g->pass_margin_m = config.sim.pedestrian_pass_margin_m;
  const auto bad = [&](const std::string& what, const core::Status& s) {
    return core::InvalidArgumentError(config.path + ": [navigation] " + what + ": " + s.message());
  };
  auto site = sim::LoadSite(config.site_path);
  if (!site.ok()) return bad("map", site.status());
  auto routing = mapping::LoadRoutingMap(
      site->map_path, {site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m},
      site->route);
  if (!routing.ok()) return bad("map", routing.status());
  g->routing = std::move(routing).value();
  if (config.navigation.route_wall_clearance_m > 0.0) {
    const mapping::BuildingOutlines walls = mapping::ExtractBuildingOutlines(
        g->routing->map, {site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m});
    mapping::WallClearance::Options wo;
    wo.clearance_m = config.navigation.route_wall_clearance_m;
    auto clearance = mapping::WallClearance::Create(walls.rings, wo);
    if (!clearance.ok()) return bad("route wall clearance", clearance.status());
    g->wall_clearance.emplace(std::move(clearance).value());
  }
  g->current_goal = launch.goal;
  g->awaiting_goal = launch.goal.empty();
  if (!launch.goal.empty()) {
    auto goal = mapping::ResolveGoal(*g->routing->places, launch.goal);
    if (goal.ok()) {
      g->goal_latlon = *goal;
    } else {
      g->goal_error = goal.status().message();
    }
  }

  mapping::LocalCostmap::Options co;
  co.window_size_m = g->config.costmap_window_m;
  co.resolution_m = g->config.costmap_resolution_m;
  co.recenter_distance_m = std::min(1.0, co.window_size_m / 4);
  co.max_range_m = std::min(10.0, 0.5 * co.window_size_m * std::sqrt(2.0));
  co.no_return_clear_range_m = std::min(4.0, co.max_range_m);
  co.obstacle_max_age_s = config.camera.obstacle_memory_s;
  auto cm = mapping::LocalCostmap::Create(co);
  if (!cm.ok()) return bad("costmap", cm.status());
  g->costmap.emplace(std::move(cm).value());

  planning::LocalPlanner::Options po;
  po.look_ahead_m = g->config.look_ahead_m;
  // Deterministic on the virtual clock: the iteration bound ends the OMPL search, the time
  // budget is a far backstop.
  po.ompl_max_iterations = 600;
  po.ompl_time_budget_s = 5.0;
  po.seed = static_cast<std::uint32_t>(launch.seed);
  // The costmap sits in the map frame of a GNSS-fused estimate that moves by decimetres between
  // fixes: more cushion than the planner's default.
  po.safety_cushion_m = 0.15;
  po.turning_radius_m = config.vehicle.turning_radius_m();
  po.footprint = planning::TwoCircleFootprint(config.vehicle.length_m, config.vehicle.width_m,
                                              config.vehicle.rear_overhang_m);
  auto planner = planning::LocalPlanner::Create(po);
  if (!planner.ok()) return bad("local planner", planner.status());
  g->planner.emplace(std::move(planner).value());

  control::PathFollower::Options fo;
  fo.wheelbase_m = config.vehicle.wheelbase_m;
  fo.max_steering_rad = config.vehicle.max_steering_rad;
  fo.max_speed_mps = g->config.max_speed_mps;
  auto follower = control::PathFollower::Create(fo);
  if (!follower.ok()) return bad("path follower", follower.status());
  g->follower.emplace(std::move(follower).value());

  control::DriveBehaviourOptions bo;
  bo.vehicle_width_m = config.vehicle.width_m;
  bo.ir_guard_m = g->config.ir_guard_m;
  bo.max_steering_rad = g->follower->options().max_steering_rad;
  auto behaviour = control::DriveBehaviour::Create(bo);
  if (!behaviour.ok()) return bad("drive behaviour", behaviour.status());
  g->behaviour.emplace(std::move(behaviour).value());

  planning::Mission::Options mo;
  mo.max_reroutes = g->config.max_reroutes;
  auto mission = planning::Mission::Create(mo);
  if (!mission.ok()) return bad("mission", mission.status());
  g->mission.emplace(std::move(mission).value());

  g->pose = pose;
  g->control = control;
  g->scan = registry->FindLatest<autopilot::scan_t>(kScan);
  g->mega = registry->FindLatest<autopilot::mega_state_t>(kMegaState);
  g->safety = registry->FindLatest<autopilot::safety_status_t>(kSafetyStatus);
  g->initial_pose_out = registry->FindLatest<autopilot::initial_pose_t>(kInitialPose);
  if (!g->pose || !g->scan || !g->mega || !g->safety || !g->control || !g->initial_pose_out)
    return core::InternalError(
        "navigation needs POSE_ESTIMATE, INITIAL_POSE, SCAN, MEGA_STATE, SAFETY_STATUS, "
        "CONTROL_COMMAND");
  // The simulator's truth scores the mission (in a replay of a sim log too: played from it).
  g->truth = registry->FindLatest<autopilot::sim_truth_t>(kSimTruth);
  g->gnss = registry->FindLatest<autopilot::gnss_fix_t>(kGnssFix);
  if (launch.simulate) {
    sim::World::Options wo = sim::WorldOptionsFromSite(*site, launch.seed);
    wo.placed_boxes = launch.placed_boxes;
    wo.pedestrian_patience_s = config.sim.pedestrian_patience_s;
    auto world = sim::World::FromOsmFile(site->map_path, wo);
    if (!world.ok()) return world.status();
    g->clearance.emplace(std::move(world).value(), config.sim.vehicle);
  }
  g->costmap_out = Logged<autopilot::costmap_t>(registry, kCostmap);
  g->route_out = Logged<autopilot::route_t>(registry, kRoute);
  g->local_path_out = Logged<autopilot::local_path_t>(registry, kLocalPath);
  g->mission_state_out = Logged<autopilot::mission_state_t>(registry, kMissionState);
  if (config.camera.depth) {
    g->depth = registry->FindLatest<perception::DepthFrame>(kDepthImage);
    const perception::PinholeCamera cam = DepthCameraOf(config.camera, config.vehicle);
    perception::DepthObstacles::Options dopt;
    dopt.stride = 1;
    auto d = perception::DepthObstacles::Create(cam, dopt);
    if (!d.ok()) return bad("depth camera", d.status());
    g->depth_obstacles.emplace(std::move(d).value());
  }
  // Absent without camera frames (a replay): the costmap then has no camera layer.
  if (config.camera.road_obstacles)
    g->road_boundary = registry->FindLatest<perception::RoadBoundary>(kRoadBoundary);
  return std::unique_ptr<NavigationGraph>(new NavigationGraph(std::move(g)));
}

core::TaskStep NavigationGraph::StepFor(const std::string& task) {
  Impl* g = impl_.get();
  if (task == kCostmapTask)
    return [g](core::TaskContext& ctx) { g->costmap_times.Time([&] { g->CostmapStep(ctx); }); };
  if (task == kLocalPlannerTask)
    return [g](core::TaskContext& ctx) { g->planner_times.Time([&] { g->PlannerStep(ctx); }); };
  if (task == kPathControllerTask) {
    return
        [g](core::TaskContext& ctx) { g->controller_times.Time([&] { g->ControllerStep(ctx); }); };
  }
  if (task == kMissionTask)
    return [g](core::TaskContext& ctx) {
      g->mission_times.Time([&] {
        g->MissionStep(ctx);
        g->PublishMissionState(ctx.now_us);
      });
    };
  return {};
}

void NavigationGraph::RequestGoal(const std::string& goal) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->pending_goal = goal;
}

void NavigationGraph::RequestPose(const std::string& where) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->pending_pose = where;
}

const mapping::RoutingMap& NavigationGraph::routing() const { return *impl_->routing; }

void NavigationGraph::RequestCancel() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->pending_cancel = true;
  impl_->pending_goal.reset();  // a goal asked for before the cancel is cancelled with it
}

MissionSummary NavigationGraph::Finish(core::TimeUs now_us) {
  Impl& g = *impl_;
  if (!g.done && !g.current_goal.empty())
    g.Finish(false, "stopped before the mission ended", now_us);
  // RUNTIME_STATS has virtual (zero) execution times in sim; these are the wall-clock ones.
  for (auto& [name, t] : {std::pair<const char*, StepTimes*>{kCostmapTask, &g.costmap_times},
                          {kLocalPlannerTask, &g.planner_times},
                          {kPathControllerTask, &g.controller_times},
                          {kMissionTask, &g.mission_times}}) {
    std::fprintf(stderr, "navigation: task %s\n", t->Summary(name).c_str());
  }
  if (!g.launch.report_png.empty()) {
    g.trace.goal = g.route.empty() ? std::nullopt : std::optional<Vec2>(g.route.back());
    g.trace.start_name = g.launch.start_place;
    g.trace.goal_name = g.current_goal;
    const core::Status s = sim::WriteMissionReport(g.launch.report_png, *g.routing->graph,
                                                   g.clearance ? &g.clearance->world() : nullptr,
                                                   g.trace, g.summary.line);
    if (!s.ok()) std::fprintf(stderr, "navigation: report: %s\n", s.message().c_str());
  }
  return g.summary;
}

}  // namespace autopilot::planning
