#include "autopilot/planning/mission.hpp"

#include <gtest/gtest.h>

#include <string>

namespace autopilot::planning {
namespace {

using Type = MissionEvent::Type;

MissionEvent Ev(Type type, core::TimeUs t_us = 0) {
  MissionEvent e;
  e.type = type;
  e.time_us = t_us;
  return e;
}
MissionEvent Goal(const std::string& goal, core::TimeUs t_us = 0) {
  MissionEvent e = Ev(Type::kGoal, t_us);
  e.goal = goal;
  return e;
}
MissionEvent RouteReady(std::uint64_t id) {
  MissionEvent e = Ev(Type::kRouteReady);
  e.goal_id = id;
  return e;
}

Mission MakeMission(const Mission::Options& options = {}) {
  auto m = Mission::Create(options);
  EXPECT_TRUE(m.ok());
  return std::move(m).value();
}

TEST(MissionTest, IdleRoutingDrivingArrived) {
  Mission m = MakeMission();
  EXPECT_EQ(m.state(), MissionState::kIdle);
  MissionOutput out = m.Handle(Goal("library"));
  EXPECT_EQ(out.state, MissionState::kRouting);
  EXPECT_EQ(out.action, MissionAction::kRequestRoute);
  EXPECT_EQ(out.goal, "library");
  EXPECT_FALSE(out.drive_allowed);
  out = m.Handle(RouteReady(out.goal_id));
  EXPECT_EQ(out.state, MissionState::kDriving);
  EXPECT_EQ(out.action, MissionAction::kStartDriving);
  EXPECT_TRUE(out.drive_allowed);
  out = m.Handle(Ev(Type::kArrived));
  EXPECT_EQ(out.state, MissionState::kArrived);
  EXPECT_EQ(out.action, MissionAction::kReportArrived);
  EXPECT_FALSE(out.drive_allowed);
  EXPECT_EQ(m.ignored_events(), 0U);
  // A new goal starts again.
  EXPECT_EQ(m.Handle(Goal("52.1,4.3")).action, MissionAction::kRequestRoute);
}

TEST(MissionTest, BlockedReroutesUntilTheLimitThenFails) {
  Mission::Options options;
  options.max_reroutes = 2;
  Mission m = MakeMission(options);
  MissionOutput out = m.Handle(Goal("cafe"));
  for (int i = 1; i <= 2; ++i) {
    out = m.Handle(RouteReady(out.goal_id));
    ASSERT_EQ(out.state, MissionState::kDriving);
    MissionEvent blocked = Ev(Type::kBlocked);
    blocked.blocked_at_s_m = 12.5 * i;
    out = m.Handle(blocked);
    EXPECT_EQ(out.state, MissionState::kRouting);
    EXPECT_EQ(out.action, MissionAction::kRequestReroute);
    EXPECT_DOUBLE_EQ(out.blocked_at_s_m, 12.5 * i);
    EXPECT_EQ(m.reroutes(), i);
  }
  out = m.Handle(RouteReady(out.goal_id));
  out = m.Handle(Ev(Type::kBlocked));
  EXPECT_EQ(out.state, MissionState::kFailed);
  EXPECT_EQ(out.action, MissionAction::kReportFailed);
  EXPECT_NE(out.reason.find("2 re-routes"), std::string::npos) << out.reason;
}

TEST(MissionTest, NoRouteAndRoutingTimeoutFail) {
  Mission m = MakeMission();
  MissionOutput out = m.Handle(Goal("nowhere"));
  MissionEvent failed = Ev(Type::kRouteFailed);
  failed.goal_id = out.goal_id;
  failed.reason = "goal not connected";
  out = m.Handle(failed);
  EXPECT_EQ(out.state, MissionState::kFailed);
  EXPECT_EQ(out.reason, "goal not connected");

  Mission slow = MakeMission();  // routing_timeout_s = 10
  slow.Handle(Goal("far", 1'000'000));
  EXPECT_EQ(slow.Tick(10'000'000).state, MissionState::kRouting);
  out = slow.Tick(11'500'000);
  EXPECT_EQ(out.state, MissionState::kFailed);
  EXPECT_EQ(out.action, MissionAction::kReportFailed);
  // A late answer to that request is stale.
  EXPECT_EQ(slow.Handle(RouteReady(1)).action, MissionAction::kNone);
  EXPECT_EQ(slow.state(), MissionState::kFailed);
}

TEST(MissionTest, FailsafeStopsAndResumesByRoutingAgain) {
  Mission m = MakeMission();
  MissionOutput out = m.Handle(Goal("lab"));
  out = m.Handle(RouteReady(out.goal_id));
  MissionEvent failsafe = Ev(Type::kFailsafe);
  failsafe.reason = "lidar silent since 0.8 s";
  out = m.Handle(failsafe);
  EXPECT_EQ(out.state, MissionState::kFailsafe);
  EXPECT_EQ(out.action, MissionAction::kStop);
  EXPECT_EQ(out.reason, "lidar silent since 0.8 s");
  EXPECT_FALSE(out.drive_allowed);
  // Nothing drives it while in failsafe; a new goal waits.
  EXPECT_EQ(m.Handle(Ev(Type::kArrived)).state, MissionState::kFailsafe);
  out = m.Handle(Goal("dorm"));
  EXPECT_EQ(out.state, MissionState::kFailsafe);
  EXPECT_EQ(out.action, MissionAction::kNone);
  out = m.Handle(Ev(Type::kFailsafeCleared));
  EXPECT_EQ(out.state, MissionState::kRouting);
  EXPECT_EQ(out.action, MissionAction::kRequestRoute);
  EXPECT_EQ(out.goal, "dorm");
  // Failsafe from idle clears back to idle.
  Mission idle = MakeMission();
  idle.Handle(Ev(Type::kFailsafe));
  EXPECT_EQ(idle.Handle(Ev(Type::kFailsafeCleared)).state, MissionState::kIdle);
}

// One failsafe timer, the mission's: a failsafe that lasts failsafe_timeout_s fails it with the
// newest reason; an idle failsafe (no goal) never does.
TEST(MissionTest, AFailsafeThatLastsFailsTheMissionWithItsNewestReason) {
  Mission::Options o;
  o.failsafe_timeout_s = 20.0;
  Mission m = MakeMission(o);
  MissionOutput out = m.Handle(Goal("lab"));
  out = m.Handle(RouteReady(out.goal_id));
  MissionEvent failsafe = Ev(Type::kFailsafe, 1'000'000);
  failsafe.reason = "EKF position std 2.4 m > 2.0 m";
  EXPECT_EQ(m.Handle(failsafe).action, MissionAction::kStop);
  failsafe.time_us = 5'000'000;
  failsafe.reason = "lidar silent since 0.8 s";
  EXPECT_EQ(m.Handle(failsafe).action, MissionAction::kNone);  // the same failsafe, reason kept
  EXPECT_EQ(m.ignored_events(), 0U);  // a repeat of the failsafe is not an event out of place
  EXPECT_EQ(m.Tick(21'000'000).action, MissionAction::kNone);
  out = m.Tick(21'000'001);
  EXPECT_EQ(out.state, MissionState::kFailed);
  EXPECT_EQ(out.action, MissionAction::kReportFailed);
  EXPECT_EQ(out.reason, "failsafe: lidar silent since 0.8 s");
  Mission idle = MakeMission(o);
  idle.Handle(Ev(Type::kFailsafe, 0));
  EXPECT_EQ(idle.Tick(100'000'000).state, MissionState::kFailsafe);
  Mission::Options bad;
  bad.failsafe_timeout_s = 0.0;
  EXPECT_FALSE(Mission::Create(bad).ok());
}

// An operator's pause is a failsafe that holds: it never times out, and the goal is driven on
// once it ends.
TEST(MissionTest, APauseHoldsWithoutTimingOut) {
  Mission::Options o;
  o.failsafe_timeout_s = 20.0;
  Mission m = MakeMission(o);
  MissionOutput out = m.Handle(Goal("lab"));
  out = m.Handle(RouteReady(out.goal_id));
  for (core::TimeUs t = 1'000'000; t <= 100'000'000; t += 1'000'000) {
    MissionEvent pause = Ev(Type::kFailsafe, t);
    pause.reason = "paused by the operator (unpause to go on)";
    pause.hold = true;
    m.Handle(pause);
    EXPECT_EQ(m.Tick(t).state, MissionState::kFailsafe) << t;
  }
  out = m.Handle(Ev(Type::kFailsafeCleared, 101'000'000));
  EXPECT_EQ(out.state, MissionState::kRouting);
  EXPECT_EQ(out.goal, "lab");
}

// Return to start: the goal becomes the start, routed from where the robot is; arriving there
// reports returned with the reason, not arrived. Taken once; during a failsafe it waits.
TEST(MissionTest, ReturnToStartRoutesBackAndReportsReturned) {
  Mission m = MakeMission();
  MissionOutput out = m.Handle(Goal("Main Building"));
  out = m.Handle(RouteReady(out.goal_id));
  ASSERT_EQ(out.state, MissionState::kDriving);
  MissionEvent back = Ev(Type::kReturnToStart, 20'000'000);
  back.goal = "start";
  back.reason = "battery_low";
  out = m.Handle(back);
  EXPECT_EQ(out.state, MissionState::kRouting);
  EXPECT_EQ(out.action, MissionAction::kRequestRoute);
  EXPECT_EQ(out.goal, "start");
  EXPECT_TRUE(m.returning());
  EXPECT_EQ(m.Handle(back).action, MissionAction::kNone);  // once
  out = m.Handle(RouteReady(out.goal_id));
  EXPECT_EQ(out.action, MissionAction::kStartDriving);
  out = m.Handle(Ev(Type::kArrived));
  EXPECT_EQ(out.state, MissionState::kReturned);
  EXPECT_EQ(out.action, MissionAction::kReportReturned);
  EXPECT_EQ(out.reason, "battery_low");
  EXPECT_STREQ(MissionStateName(out.state), "returned");
  // Asked for during a failsafe, it waits for the clear, then routes to the start.
  Mission f = MakeMission();
  out = f.Handle(Goal("lab"));
  out = f.Handle(RouteReady(out.goal_id));
  f.Handle(Ev(Type::kFailsafe));
  out = f.Handle(back);
  EXPECT_EQ(out.state, MissionState::kFailsafe);
  out = f.Handle(Ev(Type::kFailsafeCleared));
  EXPECT_EQ(out.action, MissionAction::kRequestRoute);
  EXPECT_EQ(out.goal, "start");
  // Nothing to return from while idle; a new goal ends the return.
  Mission idle = MakeMission();
  EXPECT_EQ(idle.Handle(back).action, MissionAction::kNone);
  EXPECT_FALSE(idle.returning());
  out = m.Handle(Goal("dorm"));
  EXPECT_FALSE(m.returning());
}

TEST(MissionTest, EventsThatDoNotApplyAreIgnoredAndCounted) {
  Mission m = MakeMission();
  MissionOutput out = m.Handle(RouteReady(0));
  EXPECT_EQ(out.state, MissionState::kIdle);
  EXPECT_NE(out.reason.find("ignored: route_ready in idle"), std::string::npos) << out.reason;
  m.Handle(Ev(Type::kBlocked));
  m.Handle(Goal(""));
  EXPECT_EQ(m.ignored_events(), 3U);
  // Stale route for an old goal.
  const std::uint64_t first = m.Handle(Goal("a")).goal_id;
  m.Handle(Goal("b"));
  EXPECT_EQ(m.Handle(RouteReady(first)).state, MissionState::kRouting);
  // Cancel stops and returns to idle.
  out = m.Handle(Ev(Type::kCancel));
  EXPECT_EQ(out.state, MissionState::kIdle);
  EXPECT_EQ(out.action, MissionAction::kStop);
  EXPECT_TRUE(m.goal().empty());
  Mission::Options bad;
  bad.routing_timeout_s = 0.0;
  EXPECT_FALSE(Mission::Create(bad).ok());
}

}  // namespace
}  // namespace autopilot::planning
