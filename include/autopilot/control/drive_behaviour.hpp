#pragma once
// The drive behaviours around the path follower: what the car does when following the plan is
// not enough. One state machine with five behaviours, each a pure function of its inputs:
//   heading alignment  before the mission, an estimator that has its position but waits for
//                      motion to learn its heading gets it: straight ahead, slowly, while the
//                      scan shows the way clear, for at most align_max_m;
//   IR guard           no forward command while an IR ranger reads nearer than ir_guard_m (the
//                      firmware latches a stop at its own, nearer, threshold with any forward
//                      command, and only an operator's resume releases it);
//   arc hold           held by the swept arc or the IR guard (not by the plan, not at the goal)
//                      for arc_hold_s: back up, steering the other way (a three-point turn);
//   touching retry     a local plan blocked because the car's own footprint touches something
//                      (a walker who stepped close, a box it brushed): back away every
//                      touch_retry_s, steering the other way each time; after touch_give_up_s
//                      (wedged) the plans count as blocked again (re-route, then fail);
//   backup             the recovery itself: slowly backwards for at most backup_m while the
//                      rear's arc is free, then the follower takes over from a standstill.
// Units: SI with the unit in the name; times are process-clock microseconds; distances along the
// odometer (the distance driven, any direction). The scan is in the lidar's frame.
// Thread-safety: none; one owner (the controller and the local planner's shell, under one lock).
// Edges: a backup asked for while one runs is ignored (touching retry) or restarts it (arc hold,
// as the shell asks); non-finite clearances count as clear.

#include <cstdint>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::control {

struct DriveBehaviourOptions {
  // Heading alignment.
  double align_speed_mps = 0.5;          // straight ahead at this, (0, 2]
  double align_max_m = 10.0;             // at most this far in all, (0, 100]
  double align_clear_ahead_m = 2.5;      // the footprint's corridor free this far ahead, > 0
  double align_clear_around_m = 0.6;     // nobody nearer than this all round, >= 0
  double align_corridor_margin_m = 0.3;  // the corridor: half the width plus this, >= 0
  double vehicle_width_m = 0.3;          // the car's, (0, 5]
  double lidar_min_range_m = 0.12;       // scan ranges at or below this are no return, >= 0
  // IR guard: a ranger nearer than this holds forward commands, 0 (off) or (0.12, 2] (the
  // firmware's own latch is at 0.12 m: a guard at or inside it would guard nothing).
  double ir_guard_m = 0.2;
  // Arc hold.
  double arc_hold_s = 1.5;           // held this long starts a backup, (0, 60]
  double arc_hold_margin_m = 0.15;   // arc free less than stop distance + this holds, >= 0
  double arc_hold_min_goal_m = 1.0;  // no backup this near the goal (along the plan), >= 0
  double stopped_speed_mps = 0.05;   // |speed| below this is stopped, (0, 1]
  // Touching retry.
  double touch_retry_s = 3.0;     // a backup this often while touching, (0, 60]
  double touch_give_up_s = 30.0;  // touching this long counts as blocked, > touch_retry_s
  // Backup.
  double backup_m = 0.6;                // at most this far, (0, 5]
  double backup_speed_mps = 0.25;       // backwards at this, (0, 1]
  double backup_rear_check_m = 0.5;     // the rear's arc is checked this far, (0, 5]
  double backup_rear_min_free_m = 0.3;  // the rear's arc free less than this ends it, >= 0
  double max_steering_rad = 0.45;       // backups steer fully, (0, 1.2]

  core::Status Validate() const;
};

// A command from a behaviour: speed (negative backwards), steering and why.
struct BehaviourCommand {
  double speed_mps = 0.0;
  double steering_rad = 0.0;
  std::string reason;
};

// What heading alignment sees.
struct AlignInput {
  bool waiting_for_heading = false;  // the estimator has its position, not its heading
  bool drive_allowed = false;        // the supervisor's verdict
  double speed_mps = 0.0;            // the estimate's
  double dt_s = 0.0;                 // since the last controller step
  const std::vector<float>* scan_angles_rad = nullptr;  // newest valid scan (nullptr: none)
  const std::vector<float>* scan_ranges_m = nullptr;
  double nearest_ir_m = 0.0;  // nearest IR reading, +inf with none
};

// What the arc hold sees, once per controller step.
struct ArcHoldInput {
  core::TimeUs now_us = 0;
  double arc_free_m = 0.0;       // the swept arc's free distance, +inf when clear
  double stop_distance_m = 0.0;  // the follower's
  bool ir_near = false;          // an IR ranger reads nearer than ir_guard_m
  bool has_plan = false;
  double distance_to_goal_m = 0.0;  // the follower's, along the plan
  double speed_mps = 0.0;           // the estimate's
  double follower_steering_rad = 0.0;
  double odometer_m = 0.0;
};

// A local plan's verdict on touching.
enum class TouchVerdict {
  kNotTouching,  // the plan is the planner's to judge
  kWaiting,      // touching: the car holds (and backs up when a retry is due)
  kGaveUp,       // touching for touch_give_up_s: the plan counts as blocked
};

// One backup step's outcome.
struct BackupStep {
  BehaviourCommand command;
  bool finished = false;      // this step ended the backup (command is a stop)
  bool rear_blocked = false;  // it ended because the rear's arc is not free
  double driven_m = 0.0;      // how far it has gone
};

class DriveBehaviour {
 public:
  static core::StatusOr<DriveBehaviour> Create(const DriveBehaviourOptions& options);

  const DriveBehaviourOptions& options() const { return options_; }

  // A new mission: alignment, holds, touching and any backup start afresh (counters stay).
  void Reset();

  // Heading alignment's command for one controller step (speed 0 with the reason while it
  // cannot or need not move).
  BehaviourCommand Align(const AlignInput& in);

  // IR guard: a ranger reads nearer than ir_guard_m (whatever the command).
  bool IrNear(double nearest_ir_m) const { return nearest_ir_m < options_.ir_guard_m; }
  // Holds a forward command (speed set to 0, reason "IR guard"); true when it held.
  bool HoldForIr(double nearest_ir_m, BehaviourCommand* command);

  // Arc hold, once per controller step; true when it started a backup now.
  bool UpdateArcHold(const ArcHoldInput& in);

  // Touching retry, once per local plan; `touching`: the plan is blocked by the footprint itself.
  // `started_backup` is set when a retry started a backup now.
  TouchVerdict OnPlan(core::TimeUs now_us, bool touching, double last_steering_rad,
                      double odometer_m, bool* started_backup);

  // Backup: starts one from this odometer reading with this steering.
  void StartBackup(double odometer_m, double steering_rad);
  bool backing_up() const { return backup_from_m_ >= 0.0; }
  double backup_steering_rad() const { return backup_steering_rad_; }
  // One step of a running backup; `rear_free_m`: the rear arc's free distance at the backup's
  // steering (0 when unknown).
  BackupStep StepBackup(double odometer_m, double rear_free_m);

  int backups() const { return backups_; }
  std::int64_t ir_holds() const { return ir_holds_; }
  std::int64_t touching_plans() const { return touching_plans_; }

 private:
  explicit DriveBehaviour(const DriveBehaviourOptions& options) : options_(options) {}

  DriveBehaviourOptions options_;
  double align_driven_m_ = 0.0;
  core::TimeUs arc_held_since_us_ = -1;
  core::TimeUs touching_since_us_ = -1;  // the last backup for a touching footprint
  core::TimeUs touching_first_us_ = -1;  // the plans have found the footprint touching since
  double touching_side_ = 1.0;           // the next such backup's steering side
  double backup_from_m_ = -1.0;          // < 0: not backing up
  double backup_steering_rad_ = 0.0;
  int backups_ = 0;
  std::int64_t ir_holds_ = 0;
  std::int64_t touching_plans_ = 0;
};

}  // namespace autopilot::control
