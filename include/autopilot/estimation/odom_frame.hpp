#pragma once
// The odom frame of REP-105: base_link integrated from the estimator's forward speed and yaw
// rate alone, so it is continuous - a GNSS fix, a re-accepted jump or a late measurement moves
// the map-frame estimate, never this one - and drifts slowly instead. Local navigation
// (costmap, local plan, control) runs in it: obstacles seen a second ago stay where they were
// relative to the robot whatever the map estimate does. The map -> odom transform is
// map_pose * inverse(odom_pose) at any one time, which is how map-frame routes come in.
//
// Integration is exact for a constant speed and yaw rate over each step (a circular arc), with
// the rates of the newer sample. Units: metres, radians, microseconds; yaw counter-clockwise,
// wrapped to (-pi, pi].
// Edges: the first sample only sets the time; a sample not newer than the previous one, or with
// a non-finite rate, or a step longer than `max_step_s` (a stalled estimator) moves nothing and
// is counted; never throws.
// Thread-safety: not thread-safe; one instance per estimator.

#include <cstdint>

namespace autopilot::estimation {

struct OdomPose {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

class OdomFrame {
 public:
  explicit OdomFrame(double max_step_s = 0.5) : max_step_s_(max_step_s) {}

  // Advances to t_us with the speed (along base_link x, m/s) and yaw rate (rad/s) of that time.
  const OdomPose& Update(std::int64_t t_us, double speed_mps, double yaw_rate_radps);

  const OdomPose& pose() const { return pose_; }
  std::int64_t skipped() const { return skipped_; }

 private:
  double max_step_s_;
  OdomPose pose_;
  std::int64_t last_t_us_ = 0;
  bool started_ = false;
  std::int64_t skipped_ = 0;
};

// `b` expressed in the frame where `a_in` has pose `a_out`: the rigid transform taking a_in to
// a_out applied to `b` (map point -> odom point with a_in = map pose, a_out = odom pose).
struct Point2 {
  double x_m = 0.0;
  double y_m = 0.0;
};
Point2 TransferPoint(const OdomPose& a_in, const OdomPose& a_out, const Point2& b);

}  // namespace autopilot::estimation
