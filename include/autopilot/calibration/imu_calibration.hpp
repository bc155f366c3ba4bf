#pragma once
// IMU calibration cores: gyro bias at rest (with a stillness check), accelerometer 6-position
// calibration (bias + scale, or bias + a lower-triangular scale/misalignment matrix, Ceres), and
// the magnetometer hard/soft-iron ellipsoid fit (Ceres; the sphere fit in sphere_fit.hpp is its
// hard-iron-only case and gives the start).
//
// Units and frames: the sensor's own axes; time in seconds, gyro rad/s, accelerometer m/s^2,
// magnetometer uT. Corrections: omega = omega_raw - gyro_bias; a = T (a_raw - accel_bias);
// m = A (m_raw - hard_iron), A symmetric positive definite (soft iron), |m| = field strength.
// Thread-safety: the classes are immutable after Create(); methods are const and keep no state.
// Edges: too few samples, a sensor that never keeps still, positions that do not put every axis
// both up and down, samples spread in a plane, or a solver failure give an error status with
// the reason.

#include <Eigen/Core>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::calibration {

struct ImuSample {
  double time_s = 0.0;
  Eigen::Vector3d gyro_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_mps2 = Eigen::Vector3d::Zero();
};

struct StillnessOptions {
  double window_s = 2.0;             // length of a still interval, (0, 3600]
  double max_gyro_std_radps = 0.01;  // per-axis std within it (0.57 deg/s), (0, 1]
  double max_accel_std_mps2 = 0.5;   // per-axis std within it, (0, 10]
  // A steady turn has a small std too: the mean rate's magnitude (the bias, when still) must
  // stay below this (0.2 rad/s = 11 deg/s, beyond any MEMS gyro's bias), (0, 10].
  double max_gyro_rate_radps = 0.2;
  // The mean acceleration's magnitude must be gravity within this, m/s^2, (0, 10].
  double max_gravity_error_mps2 = 1.0;
  double gravity_mps2 = 9.80665;  // [9.7, 9.9]
  int min_samples = 50;           // in one window, [5, 1e7]
  core::Status Validate() const;
};

struct StillInterval {
  double start_s = 0.0;
  double end_s = 0.0;
  int num_samples = 0;
  Eigen::Vector3d gyro_mean_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_std_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_mean_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_std_mps2 = Eigen::Vector3d::Zero();
};

// The stillest window (least largest per-axis gyro std) of `samples` (time-ordered); an error
// with the figures when even it moves more than the options allow.
core::StatusOr<StillInterval> FindStillestWindow(const std::vector<ImuSample>& samples,
                                                 const StillnessOptions& options);

// Disjoint still windows, greedily from the start (the positions of a 6-position run).
std::vector<StillInterval> FindStillWindows(const std::vector<ImuSample>& samples,
                                            const StillnessOptions& options);

// The accelerometer mean of each distinct still position: consecutive windows whose means lie
// within `merge_distance_mps2` of each other are one position (sample-weighted mean).
std::vector<Eigen::Vector3d> PositionMeans(const std::vector<StillInterval>& windows,
                                           double merge_distance_mps2);

struct GyroBiasResult {
  Eigen::Vector3d bias_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d sigma_radps = Eigen::Vector3d::Zero();  // std of the bias estimate
  StillInterval interval;
};

// Gyro bias: the mean rate over the stillest window.
core::StatusOr<GyroBiasResult> EstimateGyroBias(const std::vector<ImuSample>& samples,
                                                const StillnessOptions& options);

class AccelCalibrator {
 public:
  enum class Model {
    kBiasScale,     // bias + a diagonal scale: 6 unknowns, 6 positions
    kMisalignment,  // bias + lower-triangular T (scale and non-orthogonal axes): 9 unknowns
  };
  struct Options {
    Model model = Model::kBiasScale;
    double gravity_mps2 = 9.80665;  // local gravity, [9.7, 9.9]
    // Each axis must point within this of up and of down in some position, fraction of g,
    // (0, 1].
    double min_axis_coverage_g = 0.7;
    int max_iterations = 100;  // [1, 1000]
    core::Status Validate() const;
  };
  struct Result {
    Eigen::Vector3d bias_mps2 = Eigen::Vector3d::Zero();
    Eigen::Matrix3d transform = Eigen::Matrix3d::Identity();  // T
    double rms_residual_mps2 = 0.0;      // | |T (a - b)| - g | over the positions
    double raw_rms_residual_mps2 = 0.0;  // the same with no correction
    int num_positions = 0;
  };

  static core::StatusOr<AccelCalibrator> Create(const Options& options);
  // `position_means_mps2`: the mean accelerometer reading of each still position.
  core::StatusOr<Result> Fit(const std::vector<Eigen::Vector3d>& position_means_mps2) const;

 private:
  explicit AccelCalibrator(const Options& options) : options_(options) {}
  Options options_;
};

class EllipsoidFitter {
 public:
  struct Options {
    double huber_scale_ut = 2.0;    // robust loss bend, uT, (0, 1000]
    int min_samples = 50;           // [10, 1e7]
    double min_spread_ratio = 0.1;  // as SphereFitter, (0, 1)
    int max_iterations = 200;       // [1, 1000]
    // Samples are thinned to one (their mean) per cube of this side before fitting, so that long
    // still periods do not outweigh the rest of the sphere, uT, [0, 100]; 0 = no thinning.
    double voxel_size_ut = 2.0;
    // Bound on each soft-iron term's distance from the identity (diagonal) or from 0 (off
    // diagonal), [0.001, 0.9]; a fit that reaches it is rejected (samples on too small a cap).
    double max_soft_iron_deviation = 0.35;
    core::Status Validate() const;
  };
  struct Result {
    Eigen::Vector3d hard_iron_ut = Eigen::Vector3d::Zero();
    Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();  // A, symmetric positive definite
    double field_strength_ut = 0.0;      // |m| after correction (the sphere fit's radius)
    double rms_residual_ut = 0.0;        // | |A (m - b)| - field | over the samples
    double raw_norm_std_ut = 0.0;        // std of |m_raw| (no correction)
    double sphere_norm_std_ut = 0.0;     // std of |m_raw - b_sphere| (hard iron only)
    double corrected_norm_std_ut = 0.0;  // std of |A (m_raw - b)|
    int num_samples = 0;                 // finite input samples (the norm figures are over these)
    int num_fitted = 0;                  // after thinning
    int iterations = 0;
  };

  static core::StatusOr<EllipsoidFitter> Create(const Options& options);
  core::StatusOr<Result> Fit(const std::vector<Eigen::Vector3d>& samples_ut) const;

 private:
  explicit EllipsoidFitter(const Options& options) : options_(options) {}
  Options options_;
};

}  // namespace autopilot::calibration
