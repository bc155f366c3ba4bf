#include "autopilot/control/drive_behaviour.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace autopilot::control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

DriveBehaviour Make(DriveBehaviourOptions o = {}) {
  auto b = DriveBehaviour::Create(o);
  EXPECT_TRUE(b.ok()) << b.status().ToString();
  return std::move(b).value();
}

// A scan in the lidar frame: one return per entry (angle, range).
struct Scan {
  std::vector<float> angles, ranges;
  void Add(double angle_rad, double range_m) {
    angles.push_back(static_cast<float>(angle_rad));
    ranges.push_back(static_cast<float>(range_m));
  }
};

AlignInput Waiting(const Scan& scan) {
  AlignInput in;
  in.waiting_for_heading = true;
  in.drive_allowed = true;
  in.speed_mps = 0.5;
  in.dt_s = 0.02;
  in.scan_angles_rad = &scan.angles;
  in.scan_ranges_m = &scan.ranges;
  in.nearest_ir_m = kInf;
  return in;
}

TEST(DriveBehaviourTest, RefusesOptionsOutOfRange) {
  DriveBehaviourOptions o;
  o.ir_guard_m = 0.1;  // inside the firmware's own 0.12 m latch: guards nothing
  EXPECT_FALSE(DriveBehaviour::Create(o).ok());
  o = {};
  o.ir_guard_m = 0.0;  // off
  EXPECT_TRUE(DriveBehaviour::Create(o).ok());
  o = {};
  o.touch_give_up_s = o.touch_retry_s;
  EXPECT_FALSE(DriveBehaviour::Create(o).ok());
  o = {};
  o.backup_speed_mps = std::nan("");
  EXPECT_FALSE(DriveBehaviour::Create(o).ok());
}

TEST(DriveBehaviourTest, HeadingAlignmentDrivesStraightWhileTheWayIsClear) {
  DriveBehaviour b = Make();
  Scan clear;
  clear.Add(0.0, 6.0);       // the way ahead, 6 m
  clear.Add(M_PI / 2, 1.5);  // a wall beside, 1.5 m
  const BehaviourCommand c = b.Align(Waiting(clear));
  EXPECT_DOUBLE_EQ(c.speed_mps, 0.5);
  EXPECT_DOUBLE_EQ(c.steering_rad, 0.0);
  EXPECT_EQ(c.reason, "heading alignment: straight ahead");
}

TEST(DriveBehaviourTest, HeadingAlignmentHoldsForWhatIsAheadBesideOrOnTheIr) {
  DriveBehaviour b = Make();
  Scan ahead;
  ahead.Add(0.0, 2.0);  // inside the 2.5 m the corridor must be free
  EXPECT_EQ(b.Align(Waiting(ahead)).reason, "heading alignment: way ahead not clear");
  Scan beside;
  beside.Add(0.0, 6.0);
  beside.Add(-M_PI / 2, 0.5);  // someone 0.5 m beside the car
  EXPECT_DOUBLE_EQ(b.Align(Waiting(beside)).speed_mps, 0.0);
  Scan off_corridor;
  off_corridor.Add(std::atan2(0.6, 1.0), std::hypot(1.0, 0.6));  // 1 m ahead, 0.6 m aside
  EXPECT_DOUBLE_EQ(b.Align(Waiting(off_corridor)).speed_mps, 0.5);
  Scan clear;
  clear.Add(0.0, 6.0);
  AlignInput ir = Waiting(clear);
  ir.nearest_ir_m = 0.15;
  EXPECT_EQ(b.Align(ir).reason, "heading alignment: IR guard");
}

TEST(DriveBehaviourTest, HeadingAlignmentWaitsWithoutItsPreconditionsAndStopsAfterItsDistance) {
  DriveBehaviour b = Make();
  Scan clear;
  clear.Add(0.0, 6.0);
  AlignInput in = Waiting(clear);
  in.waiting_for_heading = false;  // converged, or no position yet
  EXPECT_EQ(b.Align(in).reason, "waiting for a converged estimate");
  in = Waiting(clear);
  in.drive_allowed = false;
  EXPECT_DOUBLE_EQ(b.Align(in).speed_mps, 0.0);
  // 0.5 m/s for 20 s is 10 m: the last step past align_max_m holds.
  in = Waiting(clear);
  in.dt_s = 1.0;
  for (int i = 0; i < 20; ++i) EXPECT_DOUBLE_EQ(b.Align(in).speed_mps, 0.5) << i;
  EXPECT_DOUBLE_EQ(b.Align(in).speed_mps, 0.0);
  b.Reset();  // a new mission aligns again
  EXPECT_DOUBLE_EQ(b.Align(in).speed_mps, 0.5);
}

TEST(DriveBehaviourTest, IrGuardHoldsForwardCommandsOnly) {
  DriveBehaviour b = Make();
  BehaviourCommand forward{0.8, 0.1, "max"};
  EXPECT_FALSE(b.HoldForIr(0.25, &forward));  // beyond the 0.2 m guard
  EXPECT_DOUBLE_EQ(forward.speed_mps, 0.8);
  EXPECT_TRUE(b.HoldForIr(0.15, &forward));
  EXPECT_DOUBLE_EQ(forward.speed_mps, 0.0);
  EXPECT_DOUBLE_EQ(forward.steering_rad, 0.1);
  EXPECT_EQ(forward.reason, "IR guard");
  BehaviourCommand stopped{0.0, 0.0, "goal"};
  EXPECT_FALSE(b.HoldForIr(0.15, &stopped));
  EXPECT_TRUE(b.IrNear(0.15));
  EXPECT_EQ(b.ir_holds(), 1);
  DriveBehaviourOptions off;
  off.ir_guard_m = 0.0;
  DriveBehaviour unguarded = Make(off);
  BehaviourCommand f{0.8, 0.0, "max"};
  EXPECT_FALSE(unguarded.HoldForIr(0.05, &f));
}

ArcHoldInput Held(core::TimeUs now_us) {
  ArcHoldInput in;
  in.now_us = now_us;
  in.arc_free_m = 0.3;
  in.stop_distance_m = 0.25;
  in.has_plan = true;
  in.distance_to_goal_m = 8.0;
  in.speed_mps = 0.0;
  in.follower_steering_rad = 0.2;
  in.odometer_m = 12.0;
  return in;
}

TEST(DriveBehaviourTest, ArcHoldBacksUpSteeringTheOtherWayAfterItsTime) {
  DriveBehaviour b = Make();
  EXPECT_FALSE(b.UpdateArcHold(Held(0)));
  EXPECT_FALSE(b.UpdateArcHold(Held(1'000'000)));
  EXPECT_FALSE(b.backing_up());
  EXPECT_TRUE(b.UpdateArcHold(Held(1'500'000)));
  EXPECT_TRUE(b.backing_up());
  EXPECT_DOUBLE_EQ(b.backup_steering_rad(), -0.45);  // the follower steered left
  EXPECT_EQ(b.backups(), 1);
}

TEST(DriveBehaviourTest, ArcHoldForgetsWhenTheHoldEndsAndIgnoresTheGoalAndMotion) {
  DriveBehaviour b = Make();
  EXPECT_FALSE(b.UpdateArcHold(Held(0)));
  ArcHoldInput free = Held(1'000'000);
  free.arc_free_m = kInf;
  EXPECT_FALSE(b.UpdateArcHold(free));  // the hold ended: the timer restarts
  EXPECT_FALSE(b.UpdateArcHold(Held(1'600'000)));
  EXPECT_FALSE(b.UpdateArcHold(Held(2'000'000)));
  EXPECT_TRUE(b.UpdateArcHold(Held(3'100'000)));
  DriveBehaviour c = Make();
  ArcHoldInput at_goal = Held(0);
  at_goal.distance_to_goal_m = 0.5;
  ArcHoldInput moving = Held(0);
  moving.speed_mps = 0.2;
  ArcHoldInput no_plan = Held(0);
  no_plan.has_plan = false;
  for (const ArcHoldInput& base : {at_goal, moving, no_plan}) {
    for (core::TimeUs t = 0; t <= 5'000'000; t += 20'000) {
      ArcHoldInput in = base;
      in.now_us = t;
      EXPECT_FALSE(c.UpdateArcHold(in));
    }
  }
  // The IR guard holding the car counts like the arc.
  ArcHoldInput ir = Held(0);
  ir.arc_free_m = kInf;
  ir.ir_near = true;
  EXPECT_FALSE(c.UpdateArcHold(ir));
  ir.now_us = 1'500'000;
  EXPECT_TRUE(c.UpdateArcHold(ir));
}

TEST(DriveBehaviourTest, BackupDrivesBackwardsUntilItsDistanceOrARearObstacle) {
  DriveBehaviour b = Make();
  b.StartBackup(10.0, 0.45);
  BackupStep s = b.StepBackup(10.2, 2.0);
  EXPECT_FALSE(s.finished);
  EXPECT_DOUBLE_EQ(s.command.speed_mps, -0.25);
  EXPECT_DOUBLE_EQ(s.command.steering_rad, 0.45);
  EXPECT_EQ(s.command.reason, "backing up: swept arc blocked");
  s = b.StepBackup(10.7, 2.0);
  EXPECT_TRUE(s.finished);
  EXPECT_FALSE(s.rear_blocked);
  EXPECT_DOUBLE_EQ(s.command.speed_mps, 0.0);
  EXPECT_EQ(s.command.reason, "backed up");
  EXPECT_FALSE(b.backing_up());
  b.StartBackup(20.0, -0.45);
  s = b.StepBackup(20.1, 0.2);  // the rear's arc has 0.2 m left
  EXPECT_TRUE(s.finished);
  EXPECT_TRUE(s.rear_blocked);
  EXPECT_NEAR(s.driven_m, 0.1, 1e-12);
}

TEST(DriveBehaviourTest, TouchingRetriesABackupEveryRetryTimeAlternatingSidesThenGivesUp) {
  DriveBehaviour b = Make();
  bool started = false;
  // The car last steered left: the first backup steers right (negative), the next left.
  EXPECT_EQ(b.OnPlan(0, true, 0.1, 5.0, &started), TouchVerdict::kWaiting);
  EXPECT_TRUE(started);
  EXPECT_DOUBLE_EQ(b.backup_steering_rad(), -0.45);
  (void)b.StepBackup(5.7, 2.0);  // done
  EXPECT_EQ(b.OnPlan(1'000'000, true, 0.0, 5.6, &started), TouchVerdict::kWaiting);
  EXPECT_FALSE(started);  // not yet 3 s since the last one
  EXPECT_EQ(b.OnPlan(3'000'000, true, 0.0, 5.6, &started), TouchVerdict::kWaiting);
  EXPECT_TRUE(started);
  EXPECT_DOUBLE_EQ(b.backup_steering_rad(), 0.45);
  // A retry due while a backup still runs starts none.
  EXPECT_EQ(b.OnPlan(6'000'000, true, 0.0, 5.7, &started), TouchVerdict::kWaiting);
  EXPECT_FALSE(started);
  EXPECT_EQ(b.OnPlan(30'000'000, true, 0.0, 5.7, &started), TouchVerdict::kGaveUp);
  EXPECT_EQ(b.touching_plans(), 4);
  // Free again: the next touch starts a fresh count.
  EXPECT_EQ(b.OnPlan(30'100'000, false, 0.0, 5.7, &started), TouchVerdict::kNotTouching);
  EXPECT_EQ(b.OnPlan(30'200'000, true, 0.0, 5.7, &started), TouchVerdict::kWaiting);
}

}  // namespace
}  // namespace autopilot::control
