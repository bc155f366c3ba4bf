#include "navigation_internal.hpp"

namespace autopilot::planning {

using namespace autopilot::config;

void NavigationGraph::Impl::PublishRoute(core::TimeUs now_us) {
  autopilot::route_t m{};
  m.header.sample_time_us = now_us;
  m.route_id = static_cast<std::int64_t>(route_id);
  m.goal = route_goal;
  m.length_m = static_cast<float>(route_length_m);
  const bool valid = FillPoints(route, &m);
  route_out->Publish(now_us, std::move(m), valid);
}

void NavigationGraph::Impl::PublishMissionState(core::TimeUs now_us) {
  autopilot::mission_state_t m{};
  m.header.sample_time_us = now_us;
  m.state = planning::MissionStateName(mission->state());
  m.goal = mission->goal();
  m.goal_id = static_cast<std::int64_t>(mission->goal_id());
  m.returning = mission->returning();
  m.return_reason = mission->return_reason();
  m.reroutes = mission->reroutes();
  {
    std::lock_guard<std::mutex> lock(mu);
    // A served goal that ended without arriving (a timeout, too many re-routes) says so: the
    // state machine may still be driving when the shell gave up on it.
    if (done && goal_sent && !summary.arrived && !summary.returned &&
        mission->state() != planning::MissionState::kIdle) {
      m.state = planning::MissionStateName(planning::MissionState::kFailed);
    }
    m.driving = driving;
    m.route_length_m = static_cast<float>(route_length_m);
    m.progress_m = static_cast<float>(progress_s_m);
    m.limit = last_limit;
  }
  m.waiting = waiting;
  mission_state_out->Publish(now_us, std::move(m));
}

bool NavigationGraph::Impl::Route(core::TimeUs now_us, std::string* why) {
  const auto e = Estimate(now_us);
  if (!e) {
    *why = "no converged estimate to route from";
    return false;
  }
  mapping::Router& router = *routing->router;
  auto from = router.SnapXy(e->x_m, e->y_m);
  if (!from.ok()) {
    *why = "start: " + from.status().message();
    return false;
  }
  auto to = return_xy ? router.SnapXy(return_xy->x(), return_xy->y())
                      : router.Snap(goal_latlon->first, goal_latlon->second);
  if (!to.ok()) {
    *why = "goal: " + to.status().message();
    return false;
  }
  auto r = router.FindRoute(*from, *to);
  if (!r.ok()) {
    *why = r.status().message();
    return false;
  }
  const Vec2 here(e->x_m, e->y_m);
  const std::vector<Vec2> routed =
      wall_clearance ? wall_clearance->Apply(mapping::RouteXy(*r)) : mapping::RouteXy(*r);
  // The robot's own position first, when it is off the route's start.
  std::vector<Vec2> xy;
  xy.reserve(routed.size() + 2);
  if (!routed.empty() && (routed.front() - here).norm() > 0.05) xy.push_back(here);
  xy.insert(xy.end(), routed.begin(), routed.end());
  if (xy.size() < 2) xy.push_back(xy.empty() ? here : xy.back());
  // Corners as arcs the car can follow without cutting them (a 1.2 m arc passes 0.5 m inside a
  // right-angle corner: on the pavement of a 2 m footway, where the kerbs are not).
  constexpr double kCornerRadiusM = 1.2;
  xy = planning::RoundCorners(xy, kCornerRadiusM);
  std::lock_guard<std::mutex> lock(mu);
  route = std::move(xy);
  route_length_m = mapping::PolylineLength(route);
  if (launch.timeout_per_route_m_s > 0 && start_us >= 0) {
    timeout_s = std::max(timeout_s, core::ToSeconds(now_us - start_us) +
                                        launch.timeout_per_route_m_s * route_length_m);
  }
  progress_s_m = 0.0;
  ++route_id;
  route_goal = return_xy ? "start" : current_goal;
  progress_mark_us = -1;
  if (first_route.empty()) first_route = route;
  trace.routes.push_back(route);
  blocked_since_us = -1;
  blocked_pending = false;
  arrived_pending = false;  // an arrival belongs to the route it was reached on
  plan.clear();
  new_plan = true;
  plan_free_m = 0.0;
  PublishRoute(now_us);
  return true;
}

void NavigationGraph::Impl::Act(const planning::MissionOutput& out, core::TimeUs now_us) {
  if (out.action != planning::MissionAction::kNone) {
    std::fprintf(stderr, "navigation: t=%.1f s mission %s -> %s%s%s\n", core::ToSeconds(now_us),
                 planning::MissionStateName(out.state), planning::MissionActionName(out.action),
                 out.reason.empty() ? "" : ": ", out.reason.c_str());
  }
  switch (out.action) {
    case planning::MissionAction::kRequestRoute:
    case planning::MissionAction::kRequestReroute: {
      if (out.action == planning::MissionAction::kRequestReroute) {
        std::vector<Vec2> r;
        {
          std::lock_guard<std::mutex> lock(mu);
          r = route;
          driving = false;
        }
        Vec2 p, dir;
        mapping::PointAtArc(r, std::max(0.0, out.blocked_at_s_m), &p, &dir);
        auto edge = routing->router->BlockEdgeNearXy(p.x(), p.y());
        std::fprintf(stderr, "navigation: route blocked at s=%.1f m (%.1f, %.1f): %s\n",
                     out.blocked_at_s_m, p.x(), p.y(),
                     edge.ok() ? ("edge " + std::to_string(*edge) + " blocked").c_str()
                               : edge.status().message().c_str());
        trace.blocked.push_back(p);
      }
      std::string why;
      planning::MissionEvent ev;
      ev.time_us = now_us;
      ev.goal_id = out.goal_id;
      if (Route(now_us, &why)) {
        ev.type = planning::MissionEvent::Type::kRouteReady;
      } else {
        ev.type = planning::MissionEvent::Type::kRouteFailed;
        ev.reason = "no route: " + why;
      }
      Act(mission->Handle(ev), now_us);
      break;
    }
    case planning::MissionAction::kStartDriving: {
      std::lock_guard<std::mutex> lock(mu);
      driving = true;
      break;
    }
    case planning::MissionAction::kStop: {
      std::lock_guard<std::mutex> lock(mu);
      driving = false;
      break;
    }
    case planning::MissionAction::kReportArrived:
      Finish(true, "", now_us);
      break;
    case planning::MissionAction::kReportFailed:
      Finish(false, out.reason, now_us);
      break;
    case planning::MissionAction::kReportReturned:
      Finish(false, out.reason, now_us, /*returned=*/true);
      break;
    case planning::MissionAction::kNone:
      break;
  }
}

// Scoring (sim): distance, collisions and clearance from the truth; never used to drive.
void NavigationGraph::Impl::Score(core::TimeUs now_us) {
  if (!truth) return;
  const auto t = truth->Latest();
  if (!t || t->header.seq == truth_seq) return;
  truth_seq = t->header.seq;
  const autopilot::sim_truth_t& s = t->payload;
  if (last_truth)
    summary.distance_m += std::hypot(s.x_m - last_truth->x_m, s.y_m - last_truth->y_m);
  if (s.collided && !last_collided) {
    ++summary.collisions;
    std::fprintf(stderr, "navigation: collision with %s at (%.2f, %.2f)\n",
                 s.collision_with.c_str(), s.x_m, s.y_m);
  }
  last_collided = s.collided;
  last_truth = s;
  if (clearance && goal_sent) {
    const double c =
        clearance->At(s.x_m, s.y_m, s.yaw_rad, core::ToSeconds(t->header.sample_time_us),
                      pedestrians_yield, yield_margin_m, pass_margin_m);
    if (summary.min_clearance_m < 0 || c < summary.min_clearance_m) summary.min_clearance_m = c;
    last_clearance_m = c;
  }
  if (trace.truth.empty() || (trace.truth.back() - Vec2(s.x_m, s.y_m)).norm() > 0.2)
    trace.truth.emplace_back(s.x_m, s.y_m);
  ScorePosition(s, t->header.sample_time_us, now_us);
}

// The estimate against the truth while driving; an episode is more than kOffM off for more
// than kEpisodeS.
void NavigationGraph::Impl::ScorePosition(const autopilot::sim_truth_t& s, core::TimeUs truth_us,
                                          core::TimeUs now_us) {
  constexpr double kOffM = 2.0;
  constexpr double kEpisodeS = 5.0;
  constexpr int kBins = 101;  // 0-5 m and beyond
  bool moving = false;
  {
    std::lock_guard<std::mutex> lock(mu);
    moving = driving && !done;
  }
  const auto e = Estimate(now_us);
  // The estimator's integrity alarm (its status while it re-localises) during an episode: that
  // episode was flagged. Checked first: the same estimate is already the re-localised one.
  // (Estimate() has no pose while it is not converged, as during the alarm: the latest message.)
  const auto latest = pose->Latest();
  const bool alarm = latest &&
                     now_us - latest->header.publish_time_us <= core::FromSeconds(0.2) &&
                     latest->payload.status.rfind("integrity:", 0) == 0;
  if (alarm && !integrity_alarm) {
    ++summary.integrity_alarms;
    if (last_error_m <= kOffM) ++summary.integrity_false_alarms;
  }
  integrity_alarm = alarm;
  if (alarm && off_since_us >= 0 && !off_flagged) {
    off_flagged = true;
    if (off_counted) ++summary.wrong_lock_flagged;
  }
  if (e) last_error_m = std::hypot(e->x_m - s.x_m, e->y_m - s.y_m);
  if (!moving || !e) {
    off_since_us = -1;
    return;
  }
  const double err = std::hypot(e->x_m - s.x_m, e->y_m - s.y_m);
  auto& h = summary.position_error_histogram;
  if (h.empty()) h.assign(kBins, 0);
  const auto bin = static_cast<std::size_t>(
      std::min(err / MissionSummary::kErrorBinM, static_cast<double>(kBins - 1)));
  ++h[bin];
  summary.position_error_max_m = std::max(summary.position_error_max_m, err);
  if (err <= kOffM) {
    off_since_us = -1;
    off_counted = false;
    off_flagged = false;
    return;
  }
  if (off_since_us < 0) off_since_us = truth_us;
  if (!off_counted && core::ToSeconds(truth_us - off_since_us) > kEpisodeS) {
    ++summary.wrong_lock_episodes;
    if (off_flagged) ++summary.wrong_lock_flagged;
    off_counted = true;
  }
}

double MissionSummary::Percentile(double q) const {
  std::int64_t n = 0;
  for (std::int64_t c : position_error_histogram) n += c;
  if (n == 0) return -1.0;
  const double want = q * static_cast<double>(n);
  std::int64_t seen = 0;
  for (std::size_t i = 0; i < position_error_histogram.size(); ++i) {
    seen += position_error_histogram[i];
    if (static_cast<double>(seen) >= want) return static_cast<double>(i + 1) * kErrorBinM;
  }
  return static_cast<double>(position_error_histogram.size()) * kErrorBinM;
}

void NavigationGraph::Impl::Finish(bool arrived, const std::string& reason, core::TimeUs now_us,
                                   bool returned) {
  if (done) return;
  waiting.clear();
  {
    std::lock_guard<std::mutex> lock(mu);
    done = true;
    driving = false;
  }
  summary.arrived = arrived;
  summary.returned = returned;
  summary.reason = arrived ? "" : reason.empty() ? "unknown" : reason;
  summary.time_s = core::ToSeconds(now_us);
  if (last_truth && !route.empty()) {
    summary.goal_error_m =
        std::hypot(last_truth->x_m - route.back().x(), last_truth->y_m - route.back().y());
  }
  char line[512];
  if (arrived) {
    std::snprintf(line, sizeof(line),
                  "mission=arrived distance_m=%.2f time_s=%.2f collisions=%d min_clearance_m=%.3f "
                  "goal_error_m=%.3f",
                  summary.distance_m, summary.time_s, summary.collisions, summary.min_clearance_m,
                  summary.goal_error_m);
  } else if (returned) {
    std::snprintf(line, sizeof(line),
                  "mission=returned reason=%s distance_m=%.2f time_s=%.2f collisions=%d "
                  "min_clearance_m=%.3f start_error_m=%.3f",
                  reason.c_str(), summary.distance_m, summary.time_s, summary.collisions,
                  summary.min_clearance_m, summary.goal_error_m);
  } else {
    std::string r = reason.empty() ? "unknown" : reason;
    std::replace(r.begin(), r.end(), '\n', ' ');
    std::snprintf(line, sizeof(line),
                  "mission=failed reason=\"%s\" distance_m=%.2f time_s=%.2f collisions=%d "
                  "min_clearance_m=%.3f",
                  r.c_str(), summary.distance_m, summary.time_s, summary.collisions,
                  summary.min_clearance_m);
  }
  summary.line = line;
  std::fprintf(stderr,
               "navigation: %d plans (%d slid, %d ompl, %d blocked, %d errors), %d re-routes, "
               "%d backups, %lld IR-guard holds, %lld plans touching; %lld depth frames, %lld "
               "camera obstacle points; %lld not-road boundaries, %lld points\n",
               plans, slid, ompl, blocked, plan_errors, mission->reroutes(), behaviour->backups(),
               static_cast<long long>(behaviour->ir_holds()),
               static_cast<long long>(behaviour->touching_plans()),
               static_cast<long long>(depth_frames), static_cast<long long>(depth_points),
               static_cast<long long>(road_boundaries),
               static_cast<long long>(road_boundary_points));
  if (launch.goals_from_lcm) {
    // The operator's missions: one line each, and the pilot waits for the next goal.
    std::printf("goal=\"%s\" %s\n", current_goal.c_str(), summary.line.c_str());
    std::fflush(stdout);
    return;
  }
  if (finished_callback) finished_callback();
}

// A new mission (an operator's goal): the per-mission state starts afresh; one still being
// driven ends as replaced.
void NavigationGraph::Impl::StartMission(const std::string& goal, core::TimeUs now_us) {
  if (!current_goal.empty() && !done) Finish(false, "replaced by the goal '" + goal + "'", now_us);
  std::fprintf(stderr, "navigation: t=%.1f s goal from the operator: %s\n", core::ToSeconds(now_us),
               goal.c_str());
  current_goal = goal;
  goal_latlon.reset();
  goal_error.clear();
  if (auto ll = mapping::ResolveGoal(*routing->places, goal); ll.ok()) {
    goal_latlon = *ll;
  } else {
    goal_error = ll.status().message();
  }
  goal_sent = false;
  start_us = now_us;
  timeout_s = config.mission_timeout_s;
  start_xy.reset();
  return_xy.reset();
  summary = MissionSummary{};
  first_route.clear();
  std::lock_guard<std::mutex> lock(mu);  // the planner and controller tasks share the rest
  trace = sim::MissionTrace{};
  awaiting_goal = false;
  done = false;
  mission_started = false;
  driving = false;
  route.clear();
  plan.clear();
  new_plan = true;
  arrived_pending = false;
  blocked_pending = false;
  blocked_since_us = -1;
  progress_s_m = 0.0;
  behaviour->Reset();
}

void NavigationGraph::Impl::TellPose(const std::string& where, const std::string& source,
                                     core::TimeUs now_us) {
  const mapping::PlaceIndex& places = *routing->places;
  auto ll = mapping::ResolveGoal(places, where);
  if (!ll.ok()) {
    std::fprintf(stderr, "navigation: t=%.1f s pose '%s' (%s): %s\n", core::ToSeconds(now_us),
                 where.c_str(), source.c_str(), ll.status().message().c_str());
    return;
  }
  autopilot::initial_pose_t m{};
  m.header.sample_time_us = now_us;
  m.position_stddev_m = static_cast<float>(config.start_pose_stddev_m);
  m.has_yaw = false;
  m.source = source + ": " + where;
  // A place is where people stand at it, not where the car can: the car stands on the way
  // nearest it. A lat,lon is taken as given.
  if (places.Resolve(where).ok()) {
    auto at = routing->router->Snap(ll->first, ll->second);
    if (!at.ok()) {
      std::fprintf(stderr, "navigation: t=%.1f s pose '%s': %s\n", core::ToSeconds(now_us),
                   where.c_str(), at.status().message().c_str());
      return;
    }
    m.x_m = at->x_m;
    m.y_m = at->y_m;
  } else {
    routing->router->ToXy(ll->first, ll->second, &m.x_m, &m.y_m);
  }
  std::fprintf(
      stderr, "navigation: t=%.1f s told the EKF the robot stands at (%.2f, %.2f) +- %.1f m (%s)\n",
      core::ToSeconds(now_us), m.x_m, m.y_m, config.start_pose_stddev_m, m.source.c_str());
  initial_pose_out->Publish(now_us, std::move(m));
}

std::string NavigationGraph::Impl::WhyNotStarted(core::TimeUs now_us, bool have_estimate) const {
  if (have_estimate) {
    const auto sv = safety->Latest();
    return "safety: " + (sv ? sv->payload.reason : std::string("no verdict"));
  }
  const auto raw = pose->Latest();
  std::string why = "no position: ";
  why += raw ? raw->payload.status : std::string("no estimate");
  const auto fix = gnss ? gnss->Latest() : nullptr;
  char b[128];
  if (gnss == nullptr) {
    // No receiver in this graph (a replay without it): nothing more to say.
  } else if (!fix || now_us - fix->header.publish_time_us > core::FromSeconds(2.0)) {
    why += " (no GNSS fix received)";
  } else if (!fix->payload.has_fix) {
    std::snprintf(b, sizeof(b), " (GNSS: no fix, %d satellites)", fix->payload.sats_used);
    why += b;
  } else {
    std::snprintf(b, sizeof(b), " (GNSS: %d satellites, HDOP %.1f)", fix->payload.sats_used,
                  static_cast<double>(fix->payload.hdop));
    why += b;
  }
  if (launch.start_place.empty()) why += "; no start place known (--at PLACE, command pose)";
  return why;
}

void NavigationGraph::Impl::MissionStep(core::TaskContext& ctx) {
  std::optional<std::string> incoming, pose_told;
  bool cancel = false;
  {
    std::lock_guard<std::mutex> lock(mu);
    incoming.swap(pending_goal);
    pose_told.swap(pending_pose);
    std::swap(cancel, pending_cancel);
  }
  if (cancel && !done && !current_goal.empty()) {
    planning::MissionEvent ev;
    ev.type = planning::MissionEvent::Type::kCancel;
    ev.time_us = ctx.now_us;
    ev.reason = "cancelled by the operator";
    Act(mission->Handle(ev), ctx.now_us);
    Finish(false, ev.reason, ctx.now_us);
  }
  if (first_step_us < 0) first_step_us = ctx.now_us;
  if (pose_told) TellPose(*pose_told, "operator", ctx.now_us);
  // The known start place, when nothing else has localised the robot by then.
  if (!start_pose_told && !launch.start_place.empty() &&
      ctx.now_us - first_step_us >= core::FromSeconds(config.start_pose_after_s)) {
    start_pose_told = true;
    if (!Estimate(ctx.now_us)) TellPose(launch.start_place, "start place", ctx.now_us);
  }
  if (incoming) StartMission(*incoming, ctx.now_us);
  if (done || current_goal.empty()) return;
  if (start_us < 0) {
    start_us = ctx.now_us;
    timeout_s = config.mission_timeout_s;
  }
  Score(ctx.now_us);
  if (!goal_error.empty()) {
    Finish(false, goal_error, ctx.now_us);
    return;
  }
  if (ctx.now_us - start_us > core::FromSeconds(timeout_s)) {
    Finish(false,
           std::string("timeout after ") + std::to_string(static_cast<int>(timeout_s)) +
               " s in state " +
               planning::MissionStateName(mission->state()),
           ctx.now_us);
    return;
  }
  const auto e = Estimate(ctx.now_us);
  if (e && (trace.estimate.empty() || (trace.estimate.back() - Vec2(e->x_m, e->y_m)).norm() > 0.2))
    trace.estimate.emplace_back(e->x_m, e->y_m);
  if (e && goal_sent && ctx.now_us >= next_sample_us) {
    const double speed = last_truth ? static_cast<double>(last_truth->speed_mps)
                                    : static_cast<double>(e->speed_mps);
    trace.timeline.push_back(
        {core::ToSeconds(ctx.now_us - start_us), std::abs(speed), last_clearance_m});
    next_sample_us = ctx.now_us + core::FromSeconds(0.5);
  }
  const auto sv = safety->Latest();
  const bool allowed = sv && sv->payload.drive_allowed;
  if ((ctx.now_us - start_us) % core::FromSeconds(10.0) == 0) {
    std::lock_guard<std::mutex> lock(mu);
    std::fprintf(stderr,
                 "navigation: t=%.0f s estimate %s (%.2f, %.2f) truth (%.2f, %.2f) driving=%d "
                 "limit=%s free=%.2f plan=%zu safety=%s\n",
                 core::ToSeconds(ctx.now_us), e ? "ok" : "none", e ? e->x_m : 0.0, e ? e->y_m : 0.0,
                 last_truth ? last_truth->x_m : 0.0, last_truth ? last_truth->y_m : 0.0,
                 driving ? 1 : 0, last_limit.c_str(), plan_free_m, plan.size(),
                 sv ? sv->payload.reason.c_str() : "none");
    if (!e) {
      const auto raw = pose->Latest();
      std::fprintf(stderr, "navigation: estimate not usable: %s\n",
                   raw ? raw->payload.status.c_str() : "no POSE_ESTIMATE");
    }
  }
  if (!goal_sent) {
    // The goal goes in once the estimate has converged and the supervisor allows driving; a
    // goal that cannot go in says why, and fails with it after start_timeout_s.
    if (!e || !allowed) {
      waiting = WhyNotStarted(ctx.now_us, e.has_value());
      if (config.start_timeout_s > 0 &&
          ctx.now_us - start_us >= core::FromSeconds(config.start_timeout_s)) {
        Finish(false,
               "cannot start in " + std::to_string(static_cast<int>(config.start_timeout_s)) +
                   " s: " + waiting,
               ctx.now_us);
      }
      return;
    }
    waiting.clear();
    planning::MissionEvent ev;
    ev.type = planning::MissionEvent::Type::kGoal;
    ev.time_us = ctx.now_us;
    ev.goal = current_goal;
    goal_sent = true;
    start_xy = Vec2(e->x_m, e->y_m);
    {
      std::lock_guard<std::mutex> lock(mu);
      mission_started = true;
    }
    Act(mission->Handle(ev), ctx.now_us);
    return;
  }
  // The supervisor's verdict drives the mission: a refusal is a failsafe (the gate already
  // holds the car; planning::Mission stops it, and fails the mission when it lasts), its clear
  // routes again from where the robot is, and RETURN_TO_START heads back to the start.
  if (!allowed) {
    planning::MissionEvent ev;
    ev.type = planning::MissionEvent::Type::kFailsafe;
    ev.time_us = ctx.now_us;
    ev.reason = sv ? sv->payload.reason : std::string("no safety verdict");
    ev.hold = sv && std::find(sv->payload.faults.begin(), sv->payload.faults.end(), "PAUSED") !=
                        sv->payload.faults.end();
    Act(mission->Handle(ev), ctx.now_us);
  } else if (mission->state() == planning::MissionState::kFailsafe) {
    planning::MissionEvent ev;
    ev.type = planning::MissionEvent::Type::kFailsafeCleared;
    ev.time_us = ctx.now_us;
    Act(mission->Handle(ev), ctx.now_us);
    return;
  }
  if (sv && sv->payload.return_to_start && !mission->returning() && start_xy) {
    std::string why =
        sv->payload.return_fault.empty() ? "return_to_start" : sv->payload.return_fault;
    std::transform(why.begin(), why.end(), why.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return_xy = start_xy;
    std::fprintf(stderr, "navigation: t=%.1f s %s: returning to the start (%.2f, %.2f)\n",
                 core::ToSeconds(ctx.now_us), why.c_str(), start_xy->x(), start_xy->y());
    {
      std::lock_guard<std::mutex> lock(mu);
      driving = false;
    }
    planning::MissionEvent ev;
    ev.type = planning::MissionEvent::Type::kReturnToStart;
    ev.time_us = ctx.now_us;
    ev.goal = "start";
    ev.reason = why;
    Act(mission->Handle(ev), ctx.now_us);
    return;
  }
  bool arrived = false, blocked_now = false;
  double blocked_s = -1.0;
  {
    std::lock_guard<std::mutex> lock(mu);
    arrived = arrived_pending;
    arrived_pending = false;
    if (blocked_pending && driving) {
      blocked_now = true;
      blocked_s = blocked_at_s_m;
      blocked_pending = false;
    }
  }
  if (arrived && mission->state() == planning::MissionState::kDriving) {
    planning::MissionEvent ev;
    ev.type = planning::MissionEvent::Type::kArrived;
    ev.time_us = ctx.now_us;
    Act(mission->Handle(ev), ctx.now_us);
    return;
  }
  if (blocked_now) {
    planning::MissionEvent ev;
    ev.type = planning::MissionEvent::Type::kBlocked;
    ev.time_us = ctx.now_us;
    ev.blocked_at_s_m = blocked_s;
    Act(mission->Handle(ev), ctx.now_us);
    return;
  }
  Act(mission->Tick(ctx.now_us), ctx.now_us);
}

}  // namespace autopilot::planning
