#include "autopilot/planning/mission.hpp"

#include <utility>

namespace autopilot::planning {

const char* MissionStateName(MissionState state) {
  switch (state) {
    case MissionState::kIdle:
      return "idle";
    case MissionState::kRouting:
      return "routing";
    case MissionState::kDriving:
      return "driving";
    case MissionState::kArrived:
      return "arrived";
    case MissionState::kFailsafe:
      return "failsafe";
    case MissionState::kFailed:
      return "failed";
    case MissionState::kReturned:
      return "returned";
  }
  return "unknown";
}

const char* MissionActionName(MissionAction action) {
  switch (action) {
    case MissionAction::kNone:
      return "none";
    case MissionAction::kRequestRoute:
      return "request_route";
    case MissionAction::kRequestReroute:
      return "request_reroute";
    case MissionAction::kStartDriving:
      return "start_driving";
    case MissionAction::kStop:
      return "stop";
    case MissionAction::kReportArrived:
      return "report_arrived";
    case MissionAction::kReportFailed:
      return "report_failed";
    case MissionAction::kReportReturned:
      return "report_returned";
  }
  return "unknown";
}

core::Status Mission::Options::Validate() const {
  if (max_reroutes < 0 || max_reroutes > 100) {
    return core::InvalidArgumentError(
        "planning::Mission::Options: max_reroutes must be in [0, 100]");
  }
  if (!(routing_timeout_s > 0.0 && routing_timeout_s <= 600.0)) {
    return core::InvalidArgumentError(
        "planning::Mission::Options: routing_timeout_s must be in (0, 600]");
  }
  if (!(failsafe_timeout_s > 0.0 && failsafe_timeout_s <= 600.0)) {
    return core::InvalidArgumentError(
        "planning::Mission::Options: failsafe_timeout_s must be in (0, 600]");
  }
  return core::Status::Ok();
}

core::StatusOr<Mission> Mission::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return Mission(options);
}

MissionOutput Mission::Output(MissionAction action, std::string reason) const {
  MissionOutput out;
  out.state = state_;
  out.action = action;
  out.goal = goal_;
  out.goal_id = goal_id_;
  out.blocked_at_s_m = action == MissionAction::kRequestReroute ? blocked_at_s_m_ : -1.0;
  out.reason = std::move(reason);
  out.drive_allowed = state_ == MissionState::kDriving;
  return out;
}

MissionOutput Mission::Ignore(const char* event) {
  ++ignored_;
  return Output(MissionAction::kNone,
                std::string("ignored: ") + event + " in " + MissionStateName(state_));
}

MissionOutput Mission::RequestRoute(core::TimeUs now_us, MissionAction action) {
  state_ = MissionState::kRouting;
  routing_since_us_ = now_us;
  ++goal_id_;
  return Output(action);
}

MissionOutput Mission::Handle(const MissionEvent& e) {
  using Type = MissionEvent::Type;
  switch (e.type) {
    case Type::kGoal:
      if (e.goal.empty()) return Ignore("empty goal");
      goal_ = e.goal;
      reroutes_ = 0;
      blocked_at_s_m_ = -1.0;
      returning_ = false;
      return_reason_.clear();
      if (state_ == MissionState::kFailsafe) {
        ++goal_id_;  // answers to the old goal's requests are stale now
        return Output(MissionAction::kNone, "goal waits for the failsafe to clear");
      }
      return RequestRoute(e.time_us, MissionAction::kRequestRoute);
    case Type::kRouteReady:
      if (state_ != MissionState::kRouting || e.goal_id != goal_id_) return Ignore("route_ready");
      state_ = MissionState::kDriving;
      return Output(MissionAction::kStartDriving);
    case Type::kRouteFailed:
      if (state_ != MissionState::kRouting || e.goal_id != goal_id_) return Ignore("route_failed");
      state_ = MissionState::kFailed;
      return Output(MissionAction::kReportFailed,
                    e.reason.empty() ? std::string("no route") : e.reason);
    case Type::kBlocked:
      if (state_ != MissionState::kDriving) return Ignore("blocked");
      if (reroutes_ >= options_.max_reroutes) {
        state_ = MissionState::kFailed;
        return Output(MissionAction::kReportFailed,
                      "blocked after " + std::to_string(reroutes_) + " re-routes");
      }
      ++reroutes_;
      blocked_at_s_m_ = e.blocked_at_s_m;
      return RequestRoute(e.time_us, MissionAction::kRequestReroute);
    case Type::kArrived:
      if (state_ != MissionState::kDriving) return Ignore("arrived");
      if (returning_) {
        state_ = MissionState::kReturned;
        return Output(MissionAction::kReportReturned, return_reason_);
      }
      state_ = MissionState::kArrived;
      return Output(MissionAction::kReportArrived);
    case Type::kFailsafe:
      // The shell repeats the event while the supervisor refuses: the same failsafe, whose
      // newest reason a timeout reports (not an event that does not apply).
      if (state_ == MissionState::kFailsafe) {
        if (!e.reason.empty()) failsafe_reason_ = e.reason;
        if (e.hold) failsafe_since_us_ = e.time_us;  // the timeout counts from the pause's end
        return Output(MissionAction::kNone);
      }
      state_ = MissionState::kFailsafe;
      failsafe_since_us_ = e.time_us;
      failsafe_reason_ = e.reason.empty() ? std::string("failsafe") : e.reason;
      return Output(MissionAction::kStop, failsafe_reason_);
    case Type::kFailsafeCleared:
      if (state_ != MissionState::kFailsafe) return Ignore("failsafe_cleared");
      // The robot may have moved: a goal still to reach is routed again from where it is.
      if (!goal_.empty()) return RequestRoute(e.time_us, MissionAction::kRequestRoute);
      state_ = MissionState::kIdle;
      return Output(MissionAction::kNone);
    case Type::kCancel:
      goal_.clear();
      ++goal_id_;
      returning_ = false;
      state_ = state_ == MissionState::kFailsafe ? MissionState::kFailsafe : MissionState::kIdle;
      return Output(MissionAction::kStop, e.reason.empty() ? std::string("cancelled") : e.reason);
    case Type::kReturnToStart:
      if (returning_ || goal_.empty() || e.goal.empty()) return Ignore("return_to_start");
      if (state_ != MissionState::kRouting && state_ != MissionState::kDriving &&
          state_ != MissionState::kFailsafe) {
        return Ignore("return_to_start");
      }
      returning_ = true;
      return_reason_ = e.reason.empty() ? std::string("return_to_start") : e.reason;
      goal_ = e.goal;
      reroutes_ = 0;
      blocked_at_s_m_ = -1.0;
      if (state_ == MissionState::kFailsafe) {
        ++goal_id_;
        return Output(MissionAction::kNone, "return to start waits for the failsafe to clear");
      }
      return RequestRoute(e.time_us, MissionAction::kRequestRoute);
  }
  return Ignore("unknown event");
}

MissionOutput Mission::Tick(core::TimeUs now_us) {
  if (state_ == MissionState::kRouting &&
      core::ToSeconds(now_us - routing_since_us_) > options_.routing_timeout_s) {
    state_ = MissionState::kFailed;
    ++goal_id_;
    return Output(MissionAction::kReportFailed, "no route within the routing timeout");
  }
  if (state_ == MissionState::kFailsafe && !goal_.empty() &&
      core::ToSeconds(now_us - failsafe_since_us_) > options_.failsafe_timeout_s) {
    state_ = MissionState::kFailed;
    ++goal_id_;
    return Output(MissionAction::kReportFailed, "failsafe: " + failsafe_reason_);
  }
  return Output(MissionAction::kNone);
}

}  // namespace autopilot::planning
