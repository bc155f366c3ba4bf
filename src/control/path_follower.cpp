#include "autopilot/control/path_follower.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace autopilot::control {
namespace {

bool In(double v, double lo, double hi) { return std::isfinite(v) && v > lo && v <= hi; }

}  // namespace

core::Status PathFollower::Options::Validate() const {
  auto bad = [](const std::string& what) {
    return core::InvalidArgumentError("control::PathFollower::Options: " + what);
  };
  if (!In(wheelbase_m, 0.05, 2.0)) return bad("wheelbase_m must be in (0.05, 2]");
  if (!In(max_steering_rad, 0.0, 1.2)) return bad("max_steering_rad must be in (0, 1.2]");
  if (!In(max_speed_mps, 0.0, 10.0)) return bad("max_speed_mps must be in (0, 10]");
  if (!In(max_look_ahead_m, 0.0, 20.0)) return bad("max_look_ahead_m must be in (0, 20]");
  if (!In(min_look_ahead_m, 0.0, max_look_ahead_m)) {
    return bad("min_look_ahead_m must be in (0, max_look_ahead_m]");
  }
  if (!(std::isfinite(look_ahead_time_s) && look_ahead_time_s >= 0.0 && look_ahead_time_s <= 5.0)) {
    return bad("look_ahead_time_s must be in [0, 5]");
  }
  if (!In(max_lateral_accel_mps2, 0.0, 10.0))
    return bad("max_lateral_accel_mps2 must be in (0, 10]");
  if (!In(max_accel_mps2, 0.0, 10.0)) return bad("max_accel_mps2 must be in (0, 10]");
  if (!In(max_decel_mps2, 0.0, 10.0)) return bad("max_decel_mps2 must be in (0, 10]");
  if (!In(comfort_decel_mps2, 0.0, max_decel_mps2)) {
    return bad("comfort_decel_mps2 must be in (0, max_decel_mps2]");
  }
  if (!In(max_jerk_mps3, 0.0, 100.0)) return bad("max_jerk_mps3 must be in (0, 100]");
  if (!(std::isfinite(stop_distance_m) && stop_distance_m >= 0.0 && stop_distance_m <= 10.0)) {
    return bad("stop_distance_m must be in [0, 10]");
  }
  if (!In(min_ttc_s, 0.0, 30.0)) return bad("min_ttc_s must be in (0, 30]");
  if (!(slow_clearance_m >= 0.0 && slow_clearance_m <= 20.0))
    return bad("slow_clearance_m must be in [0, 20]");
  if (!In(slow_speed_mps, 0.0, max_speed_mps))
    return bad("slow_speed_mps must be in (0, max_speed_mps]");
  if (!In(goal_tolerance_m, 0.0, 2.0)) return bad("goal_tolerance_m must be in (0, 2]");
  if (!In(arrived_speed_mps, 0.0, 1.0)) return bad("arrived_speed_mps must be in (0, 1]");
  if (!(std::isfinite(actuator_lag_s) && actuator_lag_s >= 0.0 && actuator_lag_s <= 2.0)) {
    return bad("actuator_lag_s must be in [0, 2]");
  }
  if (!In(creep_speed_mps, 0.0, max_speed_mps)) {
    return bad("creep_speed_mps must be in (0, max_speed_mps]");
  }
  return core::Status::Ok();
}

core::StatusOr<PathFollower> PathFollower::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return PathFollower(options);
}

void PathFollower::SetPath(const std::vector<Eigen::Vector2d>& path) {
  path_.clear();
  for (const Eigen::Vector2d& p : path) {
    if (!p.allFinite()) continue;
    if (!path_.empty() && (p - path_.back()).norm() < 1e-6) continue;  // repeated point
    path_.push_back(p);
  }
  const std::size_t n = path_.size();
  s_.assign(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) s_[i] = s_[i - 1] + (path_[i] - path_[i - 1]).norm();
  // Curvature of the circle through each point and its neighbours (Menger curvature).
  curvature_.assign(n, 0.0);
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const Eigen::Vector2d ab = path_[i] - path_[i - 1];
    const Eigen::Vector2d ac = path_[i + 1] - path_[i - 1];
    const double cross = ab.x() * ac.y() - ab.y() * ac.x();
    const double denom = ab.norm() * (path_[i + 1] - path_[i]).norm() * ac.norm();
    curvature_[i] = denom > 0.0 ? 2.0 * std::abs(cross) / denom : 0.0;
  }
  progress_ = 0;
  arrived_ = false;
}

FollowerOutput PathFollower::Stop(const std::string& why) {
  // A command of zero at once: without a path or a usable state there is nothing to ramp
  // along, and the drive gate and the firmware treat zero as stop.
  speed_cmd_ = 0.0;
  accel_cmd_ = 0.0;
  FollowerOutput out;
  out.limit = why;
  out.arrived = arrived_;
  return out;
}

FollowerOutput PathFollower::Update(const FollowerState& state, const FollowerObstacle& obstacle,
                                    double dt_s) {
  const Options& o = options_;
  if (!(dt_s > 0.0) || !std::isfinite(dt_s) || !std::isfinite(state.x_m) ||
      !std::isfinite(state.y_m) || !std::isfinite(state.yaw_rad) ||
      !std::isfinite(state.speed_mps)) {
    return Stop("bad input");
  }
  if (path_.size() < 2) return Stop("no path");
  if (arrived_) return Stop("arrived");

  // 1. Projection on the path, searched forward from the last one (a path may come back close
  // to itself: an S or a loop), up to the look-ahead plus a margin.
  const Eigen::Vector2d p(state.x_m, state.y_m);
  const double search_m = o.max_look_ahead_m + 1.0;
  std::size_t best = progress_;
  double best_d2 = std::numeric_limits<double>::infinity();
  double best_t = 0.0;
  for (std::size_t i = progress_; i + 1 < path_.size(); ++i) {
    if (s_[i] > s_[progress_] + search_m) break;
    const Eigen::Vector2d ab = path_[i + 1] - path_[i];
    const double t = std::clamp((p - path_[i]).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    const double d2 = (path_[i] + t * ab - p).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = i;
      best_t = t;
    }
  }
  progress_ = best;
  const Eigen::Vector2d seg = path_[best + 1] - path_[best];
  const double s_proj = s_[best] + best_t * seg.norm();
  const double s_end = s_.back();
  FollowerOutput out;
  const Eigen::Vector2d rel = p - (path_[best] + best_t * seg);
  out.cross_track_m = (seg.x() * rel.y() - seg.y() * rel.x()) / seg.norm();
  out.distance_to_goal_m = std::max(0.0, s_end - s_proj);

  // 2. Pure pursuit to the point L_d ahead along the path (extended straight past its end).
  const double v_now = std::max(0.0, std::max(state.speed_mps, speed_cmd_));
  const double look_ahead =
      std::clamp(o.look_ahead_time_s * v_now, o.min_look_ahead_m, o.max_look_ahead_m);
  out.look_ahead_m = look_ahead;
  const double s_target = s_proj + look_ahead;
  Eigen::Vector2d target;
  if (s_target >= s_end) {
    const Eigen::Vector2d dir = (path_.back() - path_[path_.size() - 2]).normalized();
    target = path_.back() + (s_target - s_end) * dir;
  } else {
    std::size_t i = best;
    while (i + 2 < path_.size() && s_[i + 1] < s_target) ++i;
    const double len = s_[i + 1] - s_[i];
    target = path_[i] + (path_[i + 1] - path_[i]) * ((s_target - s_[i]) / len);
  }
  const Eigen::Vector2d d = target - p;
  const double c = std::cos(state.yaw_rad);
  const double s = std::sin(state.yaw_rad);
  const double x_b = c * d.x() + s * d.y();  // target in base_link
  const double y_b = -s * d.x() + c * d.y();
  const double l2 = x_b * x_b + y_b * y_b;
  double curvature = l2 > 1e-9 ? 2.0 * y_b / l2 : 0.0;  // = 2 sin(alpha) / L_d
  // A target behind the car (a path that starts the other way): 2 sin(alpha) / L_d vanishes as
  // alpha nears pi, which would drive a wide circle; turn at full lock towards it instead (left
  // when it is dead behind).
  if (x_b < 0.0) {
    curvature = std::copysign(std::tan(o.max_steering_rad) / o.wheelbase_m, y_b == 0.0 ? 1.0 : y_b);
  }
  out.steering_rad =
      std::clamp(std::atan(o.wheelbase_m * curvature), -o.max_steering_rad, o.max_steering_rad);

  // 3. Speed target.
  double target_speed = o.max_speed_mps;
  out.limit = "max";
  const auto lower = [&](double v, const char* why) {
    if (v < target_speed) {
      target_speed = v;
      out.limit = why;
    }
  };
  const double a_c = o.comfort_decel_mps2;
  const double horizon = v_now * v_now / (2.0 * a_c) + look_ahead + 0.5;
  for (std::size_t i = best; i < path_.size() && s_[i] <= s_proj + horizon; ++i) {
    if (curvature_[i] < 1e-6) continue;
    const double v_k = std::sqrt(o.max_lateral_accel_mps2 / curvature_[i]);
    lower(std::sqrt(v_k * v_k + 2.0 * a_c * std::max(0.0, s_[i] - s_proj)), "curvature");
  }
  // Also the curvature being steered now (a robot off the path turns harder than the path).
  if (std::abs(curvature) > 1e-6) {
    lower(std::sqrt(o.max_lateral_accel_mps2 / std::abs(curvature)), "curvature");
  }
  if (std::isfinite(obstacle.distance_m)) {
    // The car keeps going about speed * actuator_lag_s after the command drops (as at the goal).
    const double room = std::max(0.0, obstacle.distance_m - o.stop_distance_m -
                                          o.actuator_lag_s * std::max(0.0, state.speed_mps));
    lower(std::sqrt(2.0 * a_c * room), "obstacle");
    lower(std::max(0.0, room / o.min_ttc_s - std::max(0.0, obstacle.closing_speed_mps)), "ttc");
  }
  if (o.slow_clearance_m > o.stop_distance_m && obstacle.clearance_m < o.slow_clearance_m) {
    const double f = std::clamp(
        (obstacle.clearance_m - o.stop_distance_m) / (o.slow_clearance_m - o.stop_distance_m), 0.0,
        1.0);
    lower(o.slow_speed_mps + (o.max_speed_mps - o.slow_speed_mps) * f, "proximity");
  }
  // The goal profile leaves room for the actuator's lag (the car keeps going about
  // speed * actuator_lag_s after the command drops) and aims at the near edge of the tolerance,
  // so that the last creep ends inside it and not past the end.
  const double goal_room = out.distance_to_goal_m - o.goal_tolerance_m -
                           o.actuator_lag_s * std::max(0.0, state.speed_mps);
  if (out.distance_to_goal_m <= o.goal_tolerance_m || goal_room <= 0.0) {
    lower(0.0, "goal");
  } else {
    lower(std::max(o.creep_speed_mps, std::sqrt(2.0 * a_c * goal_room)), "goal");
  }
  out.target_speed_mps = target_speed;

  // 4. Track the target under acceleration and jerk limits: the acceleration is kept below what
  // can still ramp to zero (at max_jerk) by the time the speed gets there. With steps of dt a
  // ramp down from a covers a^2 / (2 j) + a dt / 2, i.e. a = sqrt(h^2 + 2 j |dv|) - h with
  // h = j dt / 2; h = 3 j dt is used instead so that the last step lands below j dt even when
  // the acceleration is not a whole number of jerk steps (checked by the tests).
  const double dv = target_speed - speed_cmd_;
  const double j = o.max_jerk_mps3;
  const double half = 3.0 * j * dt_s;
  double a_des = std::copysign(std::sqrt(half * half + 2.0 * j * std::abs(dv)) - half, dv);
  a_des = std::clamp(a_des, -o.max_decel_mps2, o.max_accel_mps2);
  const double prev_accel = accel_cmd_;
  accel_cmd_ += std::clamp(a_des - accel_cmd_, -j * dt_s, j * dt_s);
  double next = speed_cmd_ + accel_cmd_ * dt_s;
  // Land on the target when that is within one jerk step of the last acceleration (the
  // shaped approach is geometric and would not reach it exactly).
  const double a_land = (target_speed - speed_cmd_) / dt_s;
  if (std::abs(target_speed - next) < 0.5 * j * dt_s * dt_s &&
      std::abs(a_land - prev_accel) <= j * dt_s) {
    next = target_speed;
    accel_cmd_ = a_land;
  }
  // Landing on zero or on cruise ends the ramp there (the last step's change is below j dt).
  if (next < 0.0 || next > o.max_speed_mps) {
    next = std::clamp(next, 0.0, o.max_speed_mps);
    accel_cmd_ = (next - speed_cmd_) / dt_s;
  }
  speed_cmd_ = next;
  out.speed_mps = speed_cmd_;
  out.accel_mps2 = accel_cmd_;

  if (out.distance_to_goal_m <= o.goal_tolerance_m && speed_cmd_ == 0.0 &&
      std::abs(state.speed_mps) < o.arrived_speed_mps) {
    arrived_ = true;
    out.arrived = true;
    out.limit = "arrived";
    out.steering_rad = 0.0;
  }
  return out;
}

}  // namespace autopilot::control
