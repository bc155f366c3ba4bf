#pragma once
// The delivery mission's state machine: idle -> routing -> driving -> arrived, with
// blocked -> re-route, failsafe (from the safety supervisor), failure, and return to start (the
// supervisor's RETURN_TO_START, e.g. a low battery): the goal becomes the start, routed again
// from where the robot is, and reaching it ends the mission as returned. A pure core: it takes
// events (from the CLI's --goal, an LCM operator command, the router, the local planner, the
// controller and the supervisor) and says what to do next; the shell does it.
//
// Units: time in us on the process clock (the events' own times). No frames.
// Thread-safety: none; one owner feeds the events in order.
// Edges: an event that does not apply in the current state (e.g. route_ready while idle, a
// stale answer to an old goal) changes nothing and is counted in ignored_events() with the
// reason in the output. A new goal replaces the current one from any state; during failsafe it
// waits until the failsafe clears. Re-routes beyond max_reroutes fail the mission. A failsafe
// that lasts failsafe_timeout_s fails it (Tick), with the newest failsafe reason; a failsafe
// event during one updates that reason and is not counted as ignored. Return to
// start is taken once per mission; asked for while in failsafe it waits for the clear.

#include <cstdint>
#include <string>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::planning {

enum class MissionState { kIdle, kRouting, kDriving, kArrived, kFailsafe, kFailed, kReturned };
const char* MissionStateName(MissionState state);

struct MissionEvent {
  enum class Type {
    kGoal,             // goal: "lat,lon" or a place name
    kRouteReady,       // the router has a route for goal_id
    kRouteFailed,      // the router has none: reason
    kBlocked,          // the local planner found the route blocked at blocked_at_s_m
    kArrived,          // the controller stopped at the goal
    kFailsafe,         // the supervisor took over: reason
    kFailsafeCleared,  // the supervisor allows driving again
    kCancel,           // the operator stops the mission
    kReturnToStart,    // the supervisor asks to head back: goal = the start, reason = why
  };
  Type type = Type::kGoal;
  core::TimeUs time_us = 0;
  std::string goal;              // kGoal
  std::uint64_t goal_id = 0;     // kRouteReady / kRouteFailed: which request it answers
  std::string reason;            // kRouteFailed, kFailsafe, kCancel, kReturnToStart
  bool hold = false;             // kFailsafe: an operator's pause, which never times out
  double blocked_at_s_m = -1.0;  // kBlocked: route arc length of the obstacle
};

enum class MissionAction {
  kNone,
  kRequestRoute,    // plan a route to goal (a fresh goal, or again after a failsafe)
  kRequestReroute,  // plan again with the blocked place (blocked_at_s_m) excluded
  kStartDriving,    // the route is ready: local planner and controller run
  kStop,            // stop the car (cancel, failsafe)
  kReportArrived,
  kReportFailed,
  kReportReturned,  // back at the start after a return to start (reason: why it returned)
};
const char* MissionActionName(MissionAction action);

struct MissionOutput {
  MissionState state = MissionState::kIdle;
  MissionAction action = MissionAction::kNone;
  std::string goal;
  std::uint64_t goal_id = 0;     // the route request this state waits for / drives
  double blocked_at_s_m = -1.0;  // kRequestReroute
  std::string reason;            // kReportFailed, kStop, or why an event was ignored
  bool drive_allowed = false;    // the controller may move the car (driving only)
};

class Mission {
 public:
  struct Options {
    int max_reroutes = 5;              // re-routes per goal before failing, [0, 100]
    double routing_timeout_s = 10.0;   // a route request without an answer fails, (0, 600]
    double failsafe_timeout_s = 20.0;  // in failsafe this long fails the mission, (0, 600]
    core::Status Validate() const;
  };

  static core::StatusOr<Mission> Create(const Options& options);

  MissionOutput Handle(const MissionEvent& event);
  // Time passes: fails a route request older than routing_timeout_s.
  MissionOutput Tick(core::TimeUs now_us);

  MissionState state() const { return state_; }
  const std::string& goal() const { return goal_; }
  std::uint64_t goal_id() const { return goal_id_; }
  int reroutes() const { return reroutes_; }
  bool returning() const { return returning_; }
  const std::string& return_reason() const { return return_reason_; }
  std::uint64_t ignored_events() const { return ignored_; }

 private:
  explicit Mission(const Options& options) : options_(options) {}
  MissionOutput Output(MissionAction action, std::string reason = {}) const;
  MissionOutput Ignore(const char* event);
  MissionOutput RequestRoute(core::TimeUs now_us, MissionAction action);

  Options options_;
  MissionState state_ = MissionState::kIdle;
  std::string goal_;
  std::uint64_t goal_id_ = 0;
  core::TimeUs routing_since_us_ = 0;
  int reroutes_ = 0;
  double blocked_at_s_m_ = -1.0;
  std::uint64_t ignored_ = 0;
  core::TimeUs failsafe_since_us_ = 0;
  std::string failsafe_reason_;
  bool returning_ = false;
  std::string return_reason_;
};

}  // namespace autopilot::planning
