#include "navigation_internal.hpp"

namespace autopilot::planning {

using namespace autopilot::config;

// Before the mission: heading alignment (control::DriveBehaviour) while the estimator has a
// position and waits for motion to learn its heading; otherwise the car holds still.
void NavigationGraph::Impl::AlignStep(double dt_s, autopilot::drive_command_t* cmd) {
  const auto raw = pose->Latest();
  const auto sv = safety->Latest();
  const auto sc = scan->Latest();
  control::AlignInput in;
  // The estimator's own flags (its status text says the same for people): a position, no
  // heading yet. With the IMU silent the supervisor refuses to drive, and alignment waits too.
  in.waiting_for_heading = raw && !raw->header.valid && raw->payload.position_initialised &&
                           !raw->payload.heading_initialised;
  in.drive_allowed = sv && sv->payload.drive_allowed;
  in.speed_mps = raw ? raw->payload.speed_mps : 0.0;
  in.dt_s = dt_s;
  if (sc && sc->header.valid) {
    in.scan_angles_rad = &sc->payload.angle_rad;
    in.scan_ranges_m = &sc->payload.range_m;
  }
  in.nearest_ir_m = NearestIrM();
  const control::BehaviourCommand c = behaviour->Align(in);
  cmd->speed_mps = static_cast<float>(c.speed_mps);
  cmd->reason = c.reason;
}

// A backup (control::DriveBehaviour) started now, and why.
void NavigationGraph::Impl::NoteBackup(core::TimeUs now_us, const std::string& why) const {
  std::fprintf(stderr, "navigation: t=%.1f s %s: backing up\n", core::ToSeconds(now_us),
               why.c_str());
}

// Backing up (recovery): the rear's arc at the backup's steering decides how far it goes; then
// the follower takes over again from a standstill.
void NavigationGraph::Impl::BackupStep(core::TimeUs now_us, const planning::PathPose& odom,
                                       autopilot::drive_command_t* cmd) {
  const double wheelbase = follower->options().wheelbase_m;
  const control::DriveBehaviourOptions& bo = behaviour->options();
  double rear_free = 0.0;
  if (latest_costmap) {
    rear_free = planning::ArcFreeDistance(*latest_costmap, odom,
                                          std::tan(behaviour->backup_steering_rad()) / wheelbase,
                                          bo.backup_rear_check_m, false, chassis);
  }
  const control::BackupStep b = behaviour->StepBackup(odometer_m, rear_free);
  if (b.finished) {
    std::fprintf(stderr, "navigation: t=%.1f s backed up %.2f m%s\n", core::ToSeconds(now_us),
                 b.driven_m, b.rear_blocked ? " (the rear is blocked)" : "");
    follower->SetPath(plan);
  }
  cmd->speed_mps = static_cast<float>(b.command.speed_mps);
  cmd->steering_rad = static_cast<float>(b.command.steering_rad);
  cmd->reason = b.command.reason;
  last_limit = cmd->reason;
  last_steering_rad = 0.0;
  control->Publish(now_us, std::move(*cmd));
}

void NavigationGraph::Impl::ControllerStep(core::TaskContext& ctx) {
  const double dt = last_control_us < 0 ? 0.02 : core::ToSeconds(ctx.now_us - last_control_us);
  last_control_us = ctx.now_us;
  const auto e = Estimate(ctx.now_us);
  autopilot::drive_command_t cmd{};
  cmd.enabled = true;  // a held zero keeps the firmware's command watchdog fed
  std::lock_guard<std::mutex> lock(mu);
  if (e) {
    const Vec2 here(e->odom_x_m, e->odom_y_m);
    if (last_pose_xy) odometer_m += (here - *last_pose_xy).norm();
    last_pose_xy = here;
    pose_history.push_back({e->header.sample_time_us, OdomPose(*e)});
    while (pose_history.size() > 60) pose_history.pop_front();
  }
  if (awaiting_goal) {
    cmd.reason = "waiting for a goal from the operator";
    control->Publish(ctx.now_us, std::move(cmd));
    return;
  }
  if (!mission_started && !done) {
    AlignStep(dt, &cmd);
    control->Publish(ctx.now_us, std::move(cmd));
    return;
  }
  if (!driving || done) {
    cmd.reason = done ? "mission ended" : "no mission driving";
    control->Publish(ctx.now_us, std::move(cmd));
    return;
  }
  if (!e) {
    cmd.reason = "no converged estimate";
    control->Publish(ctx.now_us, std::move(cmd));
    return;
  }
  if (new_plan) {
    follower->SetPath(plan);
    new_plan = false;
  }
  const planning::PathPose odom{e->odom_x_m, e->odom_y_m, e->odom_yaw_rad};
  if (behaviour->backing_up()) {
    BackupStep(ctx.now_us, odom, &cmd);
    return;
  }
  control::FollowerState st{odom.x_m, odom.y_m, odom.yaw_rad, e->speed_mps};
  control::FollowerObstacle ob;
  ob.distance_m = std::max(0.0, plan_free_m - (odometer_m - plan_odometer_m));
  // The arc the car is steering now, checked against the costmap over its braking distance: a
  // car cutting a corner or turning onto its plan brakes before it touches anything.
  // It is checked over the braking distance plus what the car and a walker coming towards it
  // close in min_ttc_s, so that the time-to-collision limit sees a pedestrian the local plan
  // slides past before the car has turned away from them.
  const control::PathFollower::Options& fo = follower->options();
  constexpr double kWalkerSpeedMps = 1.0;
  const double v = std::max(std::abs(static_cast<double>(e->speed_mps)), 0.3);
  const double check_m = fo.stop_distance_m + v * v / (2.0 * fo.comfort_decel_mps2) + 0.4 +
                         (v + kWalkerSpeedMps) * fo.min_ttc_s;
  double arc_free_m = std::numeric_limits<double>::infinity();
  if (latest_costmap) {
    const double kappa = std::tan(last_steering_rad) / fo.wheelbase_m;
    const double d =
        planning::ArcFreeDistance(*latest_costmap, odom, kappa, check_m, true, chassis);
    if (d < check_m) arc_free_m = d;
    if (costmap_seq != arc_costmap_seq) {
      arc_costmap_seq = costmap_seq;
      TrackArcObstacle(ctx.now_us, arc_free_m);
    }
  }
  if (!std::isfinite(arc_free_m)) arc_closing_mps = 0.0;
  ob.distance_m = std::min(ob.distance_m, arc_free_m);
  ob.closing_speed_mps = arc_closing_mps;
  if (fo.slow_clearance_m > 0.0)
    ob.clearance_m = ProximityClearance(ctx.now_us, odom, e->speed_mps);
  const control::FollowerOutput out = follower->Update(st, ob, dt > 0 ? dt : 0.02);
  cmd.speed_mps = static_cast<float>(out.speed_mps);
  cmd.steering_rad = static_cast<float>(out.steering_rad);
  cmd.reason = arc_free_m < check_m && out.speed_mps < 0.05 ? "swept arc blocked" : out.limit;
  // The IR guard (control::DriveBehaviour) holds forward commands while a ranger reads near;
  // held by it or the arc (not by the plan, not at the goal) for long, the car backs up a
  // little, steering the other way, so the next try meets the plan at a better angle.
  const double nearest_ir_m = NearestIrM();
  control::BehaviourCommand guarded{cmd.speed_mps, cmd.steering_rad, cmd.reason};
  if (behaviour->HoldForIr(nearest_ir_m, &guarded)) {
    cmd.speed_mps = 0.0f;
    follower->Halt();
    cmd.reason = guarded.reason;
  }
  last_limit = cmd.reason;
  last_steering_rad = out.steering_rad;
  control::ArcHoldInput hold;
  hold.now_us = ctx.now_us;
  hold.arc_free_m = arc_free_m;
  hold.stop_distance_m = fo.stop_distance_m;
  hold.ir_near = behaviour->IrNear(nearest_ir_m);
  hold.has_plan = !plan.empty();
  hold.distance_to_goal_m = out.distance_to_goal_m;
  hold.speed_mps = e->speed_mps;
  hold.follower_steering_rad = out.steering_rad;
  hold.odometer_m = odometer_m;
  if (behaviour->UpdateArcHold(hold)) {
    char why[64];
    std::snprintf(why, sizeof(why), "swept arc blocked %.2f m ahead", arc_free_m);
    NoteBackup(ctx.now_us, why);
  }
  control->Publish(ctx.now_us, std::move(cmd));
  // Arrived: the follower stopped at the end of a plan that ends at the route's end (and not
  // short of it: a plan slid around an obstacle near the goal may end metres away), or the
  // estimate is stopped within the tolerance of the route's end.
  // Or the robot's projection on the route has reached its end and the car has stopped.
  constexpr double kPlanEndNearGoalM = 0.5;
  const double to_end = route.empty() ? 1e9 : (Vec2(e->x_m, e->y_m) - route.back()).norm();
  const double remaining_m = route_length_m - progress_s_m;
  const bool stopped = std::abs(e->speed_mps) < 0.05 && out.speed_mps < 0.05;
  // The plan is in odom, the route in map.
  const bool plan_ends_at_goal = plan_reaches_goal && !plan.empty() && !route.empty() &&
                                 (plan.back() - MapToOdom(*e, route.back())).norm() <
                                     std::max(config.arrival_tolerance_m, kPlanEndNearGoalM);
  if ((out.arrived && plan_ends_at_goal) || (to_end < config.arrival_tolerance_m && stopped) ||
      (plan_reaches_goal && remaining_m < config.arrival_tolerance_m && stopped)) {
    arrived_pending = true;
  }
}

// The nearest of the IR rangers' readings in the newest valid MEGA_STATE, m; infinity with none.
double NavigationGraph::Impl::NearestIrM() const {
  double nearest = std::numeric_limits<double>::infinity();
  if (const auto m = mega->Latest(); m && m->header.valid) {
    for (const float r : m->payload.ir_range_m) {
      if (r >= 0.0f) nearest = std::min(nearest, static_cast<double>(r));
    }
  }
  return nearest;
}

// The proximity the controller slows by: the nearest obstacle ahead of the car's front or a
// step beside its way, in the costmap or (a walker the costmap has not caught up with) in the
// newest scan; less what a closing walker covers in a second, its closing speed taken from the
// scan's clearance over successive scans.
double NavigationGraph::Impl::ProximityClearance(core::TimeUs now_us,
                                                 const planning::PathPose& odom, double speed_mps) {
  constexpr double kWalkerBandM = 0.6;
  constexpr double kLookS = 1.0;
  const double max_m = follower->options().slow_clearance_m + 2.0;
  constexpr core::TimeUs kScanMaxAgeUs = 500'000;
  if (const auto sc = scan->Latest(); sc && sc->header.valid && sc->header.seq != proximity_seq) {
    proximity_seq = sc->header.seq;
    const core::TimeUs scan_t_us = sc->header.sample_time_us;
    const auto& a = sc->payload.angle_rad;
    const auto& r = sc->payload.range_m;
    std::vector<Eigen::Vector2d>& pts = proximity_points;  // reused: no allocation at 50 Hz
    pts.clear();
    for (std::size_t i = 0; i < r.size() && i < a.size(); ++i) {
      if (r[i] > 0.05f && r[i] < max_m + 1.0f)
        pts.emplace_back(vehicle.lidar_x_m + r[i] * std::cos(a[i]), r[i] * std::sin(a[i]));
    }
    const double c = planning::ForwardClearance(pts, kWalkerBandM, max_m, chassis);
    const double dt_s = core::ToSeconds(scan_t_us - scan_clearance_t_us);
    if (c < max_m && scan_clearance_m < max_m && dt_s > 0.0 && dt_s < 0.5) {
      const double closing = (scan_clearance_m - c) / dt_s - std::max(0.0, speed_mps);
      scan_closing_mps += 0.5 * (std::clamp(closing, 0.0, 2.0) - scan_closing_mps);
    } else if (c >= max_m) {
      scan_closing_mps = 0.0;
    }
    scan_clearance_m = c;
    scan_clearance_t_us = scan_t_us;
  }
  // A scan older than kScanMaxAgeUs (the lidar stopped) says nothing now.
  const bool scan_fresh = now_us - scan_clearance_t_us <= kScanMaxAgeUs;
  double nearest_m = scan_fresh ? scan_clearance_m : max_m;
  if (latest_costmap) {
    nearest_m = std::min(
        nearest_m, planning::ForwardClearance(*latest_costmap, odom, kWalkerBandM, max_m, chassis));
  }
  return std::max(0.0, nearest_m - (scan_fresh ? scan_closing_mps : 0.0) * kLookS);
}

// Once per costmap: the closing speed of what is on the arc ahead, from how its position along
// the odometer changes (0 for a parked car, the walking speed for a pedestrian coming towards
// the car), low-passed over a few costmaps; forgotten when the arc is free or what is on it
// jumps (the car steered onto another arc, the obstacle left it).
void NavigationGraph::Impl::TrackArcObstacle(core::TimeUs now_us, double arc_free_m) {
  // Another arc (the car steered): what is on it is another contact point; start again.
  constexpr double kSameArcRad = 0.05;
  const bool same_arc = std::abs(last_steering_rad - arc_steering_rad) < kSameArcRad;
  arc_steering_rad = last_steering_rad;
  if (!std::isfinite(arc_free_m) || !same_arc) {
    arc_obstacle_at_m = std::isfinite(arc_free_m) ? odometer_m + arc_free_m : -1.0;
    arc_obstacle_t_us = now_us;
    arc_closing_mps = 0.0;
    return;
  }
  const double at_m = odometer_m + arc_free_m;
  const double dt_s = core::ToSeconds(now_us - arc_obstacle_t_us);
  if (arc_obstacle_at_m >= 0.0 && dt_s > 0.0 && dt_s < 0.5) {
    const double closing = (arc_obstacle_at_m - at_m) / dt_s;
    if (std::abs(closing) < 3.0) {
      arc_closing_mps += 0.4 * (std::clamp(closing, 0.0, 2.0) - arc_closing_mps);
    } else {
      arc_closing_mps = 0.0;
    }
  }
  arc_obstacle_at_m = at_m;
  arc_obstacle_t_us = now_us;
}

}  // namespace autopilot::planning
