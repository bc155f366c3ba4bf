#pragma once
// Extended Kalman filter for a planar robot localising against known landmarks with range and
// bearing from a lidar mounted ahead of the robot centre (the thesis's landmark model).
//
// Units and frames: state (x_m, y_m, theta_rad) of base_link in the map frame (ENU, theta
// counter-clockwise from +x, kept in (-pi, pi]). Inputs: forward speed v (m/s) and yaw rate
// omega (rad/s), held over one step of dt (s). Motion (Euler, as in the thesis):
//   x += dt v cos(theta), y += dt v sin(theta), theta += dt omega,
// with input noise of variances v_var, om_var. Measurement of landmark (xl, yl) from the lidar at
// (x + d cos(theta), y + d sin(theta)):
//   r = sqrt(dx^2 + dy^2), b = atan2(dy, dx) - theta, dx = xl - x - d cos(theta), ...
// with noise variances r_var (m^2) and b_var (rad^2). Data association is known.
// Thread-safety: not thread-safe; one instance per thread. Static model functions are pure.
// Edges: Predict() with a non-finite or negative dt/input, or an update with a non-finite or
// non-positive range, a non-finite bearing, an unknown landmark index, or a lidar within
// `min_range_m` of the landmark (undefined bearing) is skipped and counted; nothing throws.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::estimation {

struct LandmarkXy {
  double x_m = 0.0;
  double y_m = 0.0;
};

class LandmarkEkf {
 public:
  using State = Eigen::Vector3d;       // x_m, y_m, theta_rad.
  using Covariance = Eigen::Matrix3d;  // m^2, m*rad, rad^2.

  struct Options {
    // Lidar offset ahead of the robot centre along base_link x, m, [0, 10].
    double lidar_offset_m = 0.0;
    // Variance of the speed input noise, (m/s)^2, (0, 1e3].
    double v_var = 0.01;
    // Variance of the yaw-rate input noise, (rad/s)^2, (0, 1e3].
    double om_var = 0.01;
    // Variance of the range noise, m^2, (0, 1e3].
    double r_var = 0.01;
    // Variance of the bearing noise, rad^2, (0, 10].
    double b_var = 0.001;
    // Steps longer than this are skipped (a gap in the log, not a step), s, (0, 1e3].
    double max_dt_s = 10.0;
    // Lidar-to-landmark distances below this give no update (bearing undefined), m, (0, 1].
    double min_range_m = 1e-3;
    core::Status Validate() const;
  };

  struct Counters {
    int64_t predictions = 0;
    int64_t predictions_skipped = 0;
    int64_t updates = 0;
    int64_t updates_skipped = 0;
  };

  // `initial_covariance` must be symmetric positive semi-definite; see Validate().
  LandmarkEkf(const Options& options, std::vector<LandmarkXy> landmarks, const State& initial,
              const Covariance& initial_covariance);

  // Propagates over dt_s with the inputs of this step. Returns false when skipped.
  bool Predict(double v_mps, double om_radps, double dt_s);
  // Fuses one range/bearing to landmarks()[landmark_index]. Returns false when skipped.
  bool UpdateRangeBearing(int landmark_index, double range_m, double bearing_rad);

  const State& state() const { return state_; }
  const Covariance& covariance() const { return covariance_; }
  const Counters& counters() const { return counters_; }
  const std::vector<LandmarkXy>& landmarks() const { return landmarks_; }

  // Pure model functions (exposed for tests and for simulators that generate data).
  static State Motion(const State& s, double v_mps, double om_radps, double dt_s);
  // d(Motion)/d(state).
  static Eigen::Matrix3d MotionJacobianState(const State& s, double v_mps, double dt_s);
  // d(Motion)/d(v, omega).
  static Eigen::Matrix<double, 3, 2> MotionJacobianInput(const State& s, double dt_s);
  // (range_m, bearing_rad), bearing wrapped to (-pi, pi].
  static Eigen::Vector2d Measure(const State& s, const LandmarkXy& l, double lidar_offset_m);
  // d(Measure)/d(state); caller ensures the lidar is not on the landmark.
  static Eigen::Matrix<double, 2, 3> MeasureJacobian(const State& s, const LandmarkXy& l,
                                                     double lidar_offset_m);
  // Wraps an angle to (-pi, pi].
  static double WrapAngle(double angle_rad);

 private:
  Options options_;
  std::vector<LandmarkXy> landmarks_;
  State state_;
  Covariance covariance_;
  Counters counters_;
};

}  // namespace autopilot::estimation
