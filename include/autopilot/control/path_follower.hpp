#pragma once
// The 50 Hz path-following controller for the Ackermann car: pure pursuit steering with a
// speed-scaled look-ahead, and a speed profile limited by path curvature (lateral acceleration),
// obstacle proximity, time-to-collision and the goal, tracked under acceleration and jerk limits
// so that the car stops smoothly at the end of the path.
//
// Pure pursuit (Coulter 1992): with the look-ahead point at angle alpha in base_link and
// distance L_d, the arc through it has curvature 2 sin(alpha) / L_d and the bicycle model's
// steering is atan(wheelbase * curvature). L_d = clamp(look_ahead_time_s * v, min, max).
// Speed target: min of max_speed_mps; sqrt(max_lateral_accel / |kappa|) at every path point
// within the braking distance, lowered by what braking at comfort_decel allows before it;
// with room = d_obstacle - stop_distance - actuator_lag_s v: sqrt(2 comfort_decel room) and
// room / min_ttc_s - the obstacle's closing speed; the proximity limit (Options);
// max(creep_speed_mps, sqrt(2 comfort_decel (d_goal - actuator_lag_s v))) until within
// goal_tolerance_m (or no room is left), then 0. The
// command follows the target with |accel| <= max_accel / max_decel and |jerk| <= max_jerk, the
// acceleration limited to sqrt(2 jerk |dv|) so that the speed reaches its target without overshoot.
//
// Units and frames: SI; the path and the state in the ENU `map` frame, the state's position is
// base_link (the rear-axle centre), speed along base_link x. Output: steering angle of the
// front wheels (rad, positive left) and speed (m/s, forward only), as drive_command_t holds.
// Thread-safety: none; one owner calls Update() at its rate with the elapsed time.
// Edges: no path (or a path of one point) commands a stop; a non-finite state or dt <= 0
// commands a stop too (and says so in `limit`). Arrived: within goal_tolerance_m of the path's
// end (along the path) and slower than arrived_speed_mps; the output then stays 0 until the next
// SetPath(). The follower never reverses.

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::control {

struct FollowerState {
  double x_m = 0.0;  // base_link (rear axle) in map
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double speed_mps = 0.0;  // measured, along base_link x
};

struct FollowerObstacle {
  // How far the car can go along the path before its footprint touches an obstacle, m; +inf
  // when nothing is in the way (the local plan's free_distance_m).
  double distance_m = std::numeric_limits<double>::infinity();
  double closing_speed_mps = 0.0;  // the obstacle's own speed towards the robot, >= 0
  // From the footprint's front to the nearest obstacle ahead of it, on the path or beside it
  // (planning::ForwardClearance), m; +inf when none is near.
  double clearance_m = std::numeric_limits<double>::infinity();
};

struct FollowerOutput {
  double speed_mps = 0.0;     // command, >= 0
  double steering_rad = 0.0;  // command, within +-max_steering_rad
  double accel_mps2 = 0.0;    // acceleration of the speed command
  double target_speed_mps = 0.0;
  double cross_track_m = 0.0;       // signed distance to the path, positive: robot left of it
  double distance_to_goal_m = 0.0;  // along the path
  double look_ahead_m = 0.0;
  bool arrived = false;
  std::string limit;  // what set the target: "max", "curvature", "obstacle", "ttc", "proximity",
                      // "goal", "arrived", "no path", "bad input"
};

class PathFollower {
 public:
  struct Options {
    double wheelbase_m = 0.26;            // (0.05, 2]
    double max_steering_rad = 0.45;       // (0, 1.2]
    double max_speed_mps = 1.0;           // cruise, (0, 10]
    double min_look_ahead_m = 0.35;       // (0, max_look_ahead_m]
    double max_look_ahead_m = 2.0;        // (0, 20]
    double look_ahead_time_s = 0.6;       // L_d = this * speed, clamped, [0, 5]
    double max_lateral_accel_mps2 = 0.8;  // (0, 10]
    double max_accel_mps2 = 0.8;          // (0, 10]
    double max_decel_mps2 = 1.2;          // (0, 10]
    double comfort_decel_mps2 = 0.6;      // profiles brake at this, (0, max_decel_mps2]
    double max_jerk_mps3 = 3.0;           // (0, 100]
    double stop_distance_m = 0.4;         // standstill this far from an obstacle, [0, 10]
    double min_ttc_s = 1.5;               // (0, 30]
    // Obstacle proximity: with something within slow_clearance_m ahead (a pedestrian may step
    // into the way), the target falls linearly from max_speed_mps at slow_clearance_m to
    // slow_speed_mps at stop_distance_m. slow_clearance_m [0, 20] (0: off), slow_speed_mps
    // (0, max_speed_mps].
    double slow_clearance_m = 1.5;
    double slow_speed_mps = 0.3;
    double goal_tolerance_m = 0.05;   // (0, 2]
    double arrived_speed_mps = 0.03;  // (0, 1]
    double actuator_lag_s = 0.25;     // speed lag of the drive (the sim motor's time
                                      // constant); the goal profile allows for it, [0, 2]
    double creep_speed_mps = 0.06;    // least target short of the goal, (0, max_speed_mps]
    core::Status Validate() const;
  };

  static core::StatusOr<PathFollower> Create(const Options& options);

  // A new path (map frame, in driving order); resets the progress and the arrived flag. The
  // speed command carries over so a new plan does not jerk the car.
  void SetPath(const std::vector<Eigen::Vector2d>& path);
  FollowerOutput Update(const FollowerState& state, const FollowerObstacle& obstacle, double dt_s);
  // Something outside the follower held the car (the IR guard): its speed command is 0 now, and
  // the next Update ramps up from there under the acceleration and jerk limits.
  void Halt() {
    speed_cmd_ = 0.0;
    accel_cmd_ = 0.0;
  }

  const Options& options() const { return options_; }

 private:
  explicit PathFollower(const Options& options) : options_(options) {}
  FollowerOutput Stop(const std::string& why);

  Options options_;
  std::vector<Eigen::Vector2d> path_;
  std::vector<double> s_;          // arc length at each path point
  std::vector<double> curvature_;  // |kappa| at each point, 1/m
  std::size_t progress_ = 0;       // segment index of the last projection
  bool arrived_ = false;
  double speed_cmd_ = 0.0;
  double accel_cmd_ = 0.0;
};

}  // namespace autopilot::control
