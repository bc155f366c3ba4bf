#include "navigation_internal.hpp"

namespace autopilot::planning {

using namespace autopilot::config;
namespace {
// The goal's last metres: a block there is the goal against an obstacle (stop short), not a
// blocked route (re-route).
constexpr double kGoalZoneM = 3.0;
}  // namespace

// Nav2's progress checker: driving for no_progress_s without getting 0.5 m further along the
// route (a passage the local plan calls free but the swept arc refuses, a car boxed in between
// a box and a wall) is a blocked route, just ahead of the robot: the mission re-routes around it.
// Not in the goal's last metres, where the goal-against-an-obstacle cut stops the delivery.
void NavigationGraph::Impl::WatchProgress(core::TimeUs now_us, double length_m) {
  constexpr double kProgressM = 0.5;
  constexpr double kBlockedAheadM = 1.0;
  if (progress_mark_us < 0 || progress_s_m >= progress_mark_s_m + kProgressM) {
    progress_mark_s_m = progress_s_m;
    progress_mark_us = now_us;
    return;
  }
  if (!(config.no_progress_s > 0.0) || blocked_pending ||
      now_us - progress_mark_us < core::FromSeconds(config.no_progress_s) ||
      progress_s_m > length_m - kGoalZoneM) {
    return;
  }
  std::fprintf(stderr, "navigation: t=%.1f s no progress for %.0f s at s=%.1f m: blocked\n",
               core::ToSeconds(now_us), core::ToSeconds(now_us - progress_mark_us), progress_s_m);
  blocked_pending = true;
  blocked_at_s_m = progress_s_m + kBlockedAheadM;
  progress_mark_us = now_us;
}

void NavigationGraph::Impl::PlannerStep(core::TaskContext& ctx) {
  std::vector<Vec2> r;
  std::shared_ptr<const mapping::Costmap2d> grid;
  double length = 0.0;
  {
    std::lock_guard<std::mutex> lock(mu);
    if (!driving) {
      progress_mark_us = -1;  // held (failsafe, routing): the watchdog starts again after
      return;
    }
    r = route;
    grid = latest_costmap;
    length = route_length_m;
  }
  const auto e = Estimate(ctx.now_us);
  if (!e || !grid || r.size() < 2) return;
  // The costmap and the plan are in the odom frame: the route comes in through this estimate's
  // map -> odom transform, so a GNSS correction moves the route, never the obstacles.
  auto plan_or =
      planner->Plan(MapToOdom(*e, r), {e->odom_x_m, e->odom_y_m, e->odom_yaw_rad}, *grid);
  std::lock_guard<std::mutex> lock(mu);
  if (!plan_or.ok()) {
    ++plan_errors;
    PublishLocalPath(ctx.now_us, nullptr, "error");
    return;
  }
  const planning::LocalPlan& p = *plan_or;
  ++plans;
  progress_s_m = p.route_start_s_m;
  WatchProgress(ctx.now_us, length);
  // The goal itself against an obstacle (a door on a building's outline, a parked car on the
  // delivery point): the delivery stops in front of it, the route is cut there.
  constexpr double kStopShortM = 0.6;
  if (p.status == planning::LocalPlanStatus::kBlocked && p.blocked_at_s_m >= 0 &&
      p.blocked_at_s_m > length - kGoalZoneM &&
      p.blocked_at_s_m - kStopShortM > p.route_start_s_m + 0.3) {
    const double end_s = p.blocked_at_s_m - kStopShortM;
    Vec2 end, dir;
    mapping::PointAtArc(route, end_s, &end, &dir);
    std::vector<Vec2> cut;
    double s = 0.0;
    for (std::size_t i = 0; i < route.size(); ++i) {
      if (i > 0) s += (route[i] - route[i - 1]).norm();
      if (s >= end_s) break;
      cut.push_back(route[i]);
    }
    cut.push_back(end);
    std::fprintf(stderr,
                 "navigation: t=%.1f s the goal is against an obstacle: stopping %.1f m "
                 "short, at (%.2f, %.2f)\n",
                 core::ToSeconds(ctx.now_us), length - end_s, end.x(), end.y());
    route = std::move(cut);
    route_length_m = mapping::PolylineLength(route);
    if (!trace.routes.empty()) trace.routes.back() = route;
    blocked_since_us = -1;
    PublishRoute(ctx.now_us);
    return;
  }
  // Something stands against the car (a walker who stepped close, a box it brushed): no edge of
  // the route is to blame, and a re-route would not move it (control::DriveBehaviour's
  // touching retry backs the car away while it lasts, then gives up to the blocked handling).
  bool started_backup = false;
  const control::TouchVerdict touch =
      behaviour->OnPlan(ctx.now_us, p.status == planning::LocalPlanStatus::kBlocked && p.touching,
                        last_steering_rad, odometer_m, &started_backup);
  if (started_backup) NoteBackup(ctx.now_us, p.reason);
  if (touch == control::TouchVerdict::kWaiting) {
    ++blocked;
    plan.clear();
    new_plan = true;
    plan_free_m = 0.0;
    blocked_since_us = -1;
    PublishLocalPath(ctx.now_us, &p, "touching");
    return;
  }
  if (p.status == planning::LocalPlanStatus::kBlocked) {
    ++blocked;
    if (blocked_since_us < 0) {
      blocked_since_us = ctx.now_us;
      std::fprintf(stderr, "navigation: t=%.1f s local plan blocked at s=%.1f m: %s\n",
                   core::ToSeconds(ctx.now_us), p.blocked_at_s_m, p.reason.c_str());
    }
    plan.clear();
    new_plan = true;
    plan_free_m = 0.0;
    if (ctx.now_us - blocked_since_us >= core::FromSeconds(config.blocked_confirm_s) &&
        !blocked_pending) {
      blocked_pending = true;
      blocked_at_s_m = p.blocked_at_s_m >= 0 ? p.blocked_at_s_m : p.route_start_s_m;
    }
    PublishLocalPath(ctx.now_us, &p, "blocked");
    return;
  }
  blocked_since_us = -1;
  if (p.status == planning::LocalPlanStatus::kSlid) ++slid;
  if (p.status == planning::LocalPlanStatus::kOmpl) ++ompl;
  if (p.status != planning::LocalPlanStatus::kFollowRoute) {
    const Vec2 here(e->x_m, e->y_m);
    if (trace.avoided.empty() || (trace.avoided.back() - here).norm() > 0.5)
      trace.avoided.push_back(here);
  }
  plan.clear();
  for (const auto& w : p.waypoints) plan.emplace_back(w.x_m, w.y_m);
  plan_reaches_goal = p.route_start_s_m + planner->options().look_ahead_m >= length - 1e-3;
  plan_free_m = p.free_distance_m;
  plan_odometer_m = odometer_m;
  new_plan = true;
  PublishLocalPath(ctx.now_us, &p, planning::LocalPlanStatusName(p.status));
}

void NavigationGraph::Impl::PublishLocalPath(core::TimeUs now_us, const planning::LocalPlan* p,
                                             const char* status) {
  autopilot::local_path_t m{};
  m.header.sample_time_us = now_us;
  m.route_id = static_cast<std::int64_t>(route_id);
  m.status = status;
  m.blocked_at_s_m = -1.0f;
  if (p != nullptr) {
    m.reason = p->reason;
    m.route_start_s_m = static_cast<float>(p->route_start_s_m);
    m.blocked_at_s_m = static_cast<float>(p->blocked_at_s_m);
  }
  m.free_distance_m = static_cast<float>(plan_free_m);
  m.reaches_goal = plan_reaches_goal;
  const bool valid = FillPoints(plan, &m);
  local_path_out->Publish(now_us, std::move(m), valid);
}

}  // namespace autopilot::planning
