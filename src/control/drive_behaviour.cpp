#include "autopilot/control/drive_behaviour.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace autopilot::control {
namespace {

bool In(double v, double lo, double hi) { return std::isfinite(v) && v > lo && v <= hi; }
bool AtLeast(double v, double lo) { return std::isfinite(v) && v >= lo; }

}  // namespace

core::Status DriveBehaviourOptions::Validate() const {
  auto bad = [](const std::string& what) {
    return core::InvalidArgumentError("control::DriveBehaviourOptions: " + what);
  };
  if (!In(align_speed_mps, 0.0, 2.0)) return bad("align_speed_mps must be in (0, 2]");
  if (!In(align_max_m, 0.0, 100.0)) return bad("align_max_m must be in (0, 100]");
  if (!In(align_clear_ahead_m, 0.0, 100.0)) return bad("align_clear_ahead_m must be in (0, 100]");
  if (!AtLeast(align_clear_around_m, 0.0)) return bad("align_clear_around_m must be >= 0");
  if (!AtLeast(align_corridor_margin_m, 0.0)) return bad("align_corridor_margin_m must be >= 0");
  if (!In(vehicle_width_m, 0.0, 5.0)) return bad("vehicle_width_m must be in (0, 5]");
  if (!AtLeast(lidar_min_range_m, 0.0)) return bad("lidar_min_range_m must be >= 0");
  if (!(ir_guard_m == 0.0 || In(ir_guard_m, 0.12, 2.0)))
    return bad("ir_guard_m must be 0 (off) or in (0.12, 2]");
  if (!In(arc_hold_s, 0.0, 60.0)) return bad("arc_hold_s must be in (0, 60]");
  if (!AtLeast(arc_hold_margin_m, 0.0)) return bad("arc_hold_margin_m must be >= 0");
  if (!AtLeast(arc_hold_min_goal_m, 0.0)) return bad("arc_hold_min_goal_m must be >= 0");
  if (!In(stopped_speed_mps, 0.0, 1.0)) return bad("stopped_speed_mps must be in (0, 1]");
  if (!In(touch_retry_s, 0.0, 60.0)) return bad("touch_retry_s must be in (0, 60]");
  if (!(std::isfinite(touch_give_up_s) && touch_give_up_s > touch_retry_s))
    return bad("touch_give_up_s must be > touch_retry_s");
  if (!In(backup_m, 0.0, 5.0)) return bad("backup_m must be in (0, 5]");
  if (!In(backup_speed_mps, 0.0, 1.0)) return bad("backup_speed_mps must be in (0, 1]");
  if (!In(backup_rear_check_m, 0.0, 5.0)) return bad("backup_rear_check_m must be in (0, 5]");
  if (!AtLeast(backup_rear_min_free_m, 0.0)) return bad("backup_rear_min_free_m must be >= 0");
  if (!In(max_steering_rad, 0.0, 1.2)) return bad("max_steering_rad must be in (0, 1.2]");
  return core::Status::Ok();
}

core::StatusOr<DriveBehaviour> DriveBehaviour::Create(const DriveBehaviourOptions& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return DriveBehaviour(options);
}

void DriveBehaviour::Reset() {
  align_driven_m_ = 0.0;
  backup_from_m_ = -1.0;
  arc_held_since_us_ = -1;
  touching_since_us_ = -1;
  touching_first_us_ = -1;
}

BehaviourCommand DriveBehaviour::Align(const AlignInput& in) {
  BehaviourCommand cmd;
  cmd.reason = "waiting for a converged estimate";
  if (!in.waiting_for_heading || !in.drive_allowed) return cmd;
  align_driven_m_ += std::abs(in.speed_mps) * in.dt_s;
  if (align_driven_m_ > options_.align_max_m) return cmd;
  double ahead_m = std::numeric_limits<double>::infinity();
  double nearest_m = std::numeric_limits<double>::infinity();
  if (in.scan_angles_rad != nullptr && in.scan_ranges_m != nullptr) {
    const std::vector<float>& a = *in.scan_angles_rad;
    const std::vector<float>& r = *in.scan_ranges_m;
    const double corridor_m = 0.5 * options_.vehicle_width_m + options_.align_corridor_margin_m;
    for (std::size_t i = 0; i < std::min(a.size(), r.size()); ++i) {
      if (!(r[i] > static_cast<float>(options_.lidar_min_range_m))) continue;
      const double x = r[i] * std::cos(a[i]);
      const double y = r[i] * std::sin(a[i]);
      if (x > 0.0 && std::abs(y) < corridor_m) ahead_m = std::min(ahead_m, x);
      nearest_m = std::min(nearest_m, static_cast<double>(r[i]));
    }
  }
  // Also someone close beside the car.
  if (ahead_m < options_.align_clear_ahead_m || nearest_m < options_.align_clear_around_m) {
    cmd.reason = "heading alignment: way ahead not clear";
    return cmd;
  }
  if (in.nearest_ir_m < options_.ir_guard_m) {
    cmd.reason = "heading alignment: IR guard";
    return cmd;
  }
  cmd.speed_mps = options_.align_speed_mps;
  cmd.reason = "heading alignment: straight ahead";
  return cmd;
}

bool DriveBehaviour::HoldForIr(double nearest_ir_m, BehaviourCommand* command) {
  if (!IrNear(nearest_ir_m) || !(command->speed_mps > 0.0)) return false;
  command->speed_mps = 0.0;
  command->reason = "IR guard";
  ++ir_holds_;
  return true;
}

bool DriveBehaviour::UpdateArcHold(const ArcHoldInput& in) {
  const bool holds =
      (in.arc_free_m < in.stop_distance_m + options_.arc_hold_margin_m || in.ir_near) &&
      in.has_plan && in.distance_to_goal_m > options_.arc_hold_min_goal_m &&
      std::abs(in.speed_mps) < options_.stopped_speed_mps;
  if (!holds) {
    arc_held_since_us_ = -1;
    return false;
  }
  if (arc_held_since_us_ < 0) {
    arc_held_since_us_ = in.now_us;
    return false;
  }
  if (in.now_us - arc_held_since_us_ < core::FromSeconds(options_.arc_hold_s)) return false;
  arc_held_since_us_ = -1;
  StartBackup(in.odometer_m, -std::copysign(options_.max_steering_rad, in.follower_steering_rad));
  return true;
}

TouchVerdict DriveBehaviour::OnPlan(core::TimeUs now_us, bool touching, double last_steering_rad,
                                    double odometer_m, bool* started_backup) {
  *started_backup = false;
  if (!touching) {
    touching_first_us_ = -1;
    touching_since_us_ = -1;
    return TouchVerdict::kNotTouching;
  }
  if (touching_first_us_ < 0) {
    touching_first_us_ = now_us;
    touching_side_ = last_steering_rad > 0.0 ? -1.0 : 1.0;
  }
  if (now_us - touching_first_us_ >= core::FromSeconds(options_.touch_give_up_s))
    return TouchVerdict::kGaveUp;
  ++touching_plans_;
  if (touching_since_us_ < 0 ||
      now_us - touching_since_us_ >= core::FromSeconds(options_.touch_retry_s)) {
    touching_since_us_ = now_us;
    if (!backing_up()) {
      StartBackup(odometer_m, touching_side_ * options_.max_steering_rad);
      touching_side_ = -touching_side_;
      *started_backup = true;
    }
  }
  return TouchVerdict::kWaiting;
}

void DriveBehaviour::StartBackup(double odometer_m, double steering_rad) {
  backup_from_m_ = odometer_m;
  backup_steering_rad_ = steering_rad;
  ++backups_;
}

BackupStep DriveBehaviour::StepBackup(double odometer_m, double rear_free_m) {
  BackupStep out;
  out.driven_m = odometer_m - backup_from_m_;
  if (out.driven_m >= options_.backup_m || rear_free_m < options_.backup_rear_min_free_m) {
    out.finished = true;
    out.rear_blocked = out.driven_m < options_.backup_m;
    out.command.reason = "backed up";
    backup_from_m_ = -1.0;
    return out;
  }
  out.command.speed_mps = -options_.backup_speed_mps;
  out.command.steering_rad = backup_steering_rad_;
  out.command.reason = "backing up: swept arc blocked";
  return out;
}

}  // namespace autopilot::control
