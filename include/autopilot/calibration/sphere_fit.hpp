#pragma once
// Magnetometer hard-iron calibration: fits a sphere (centre, radius) to raw magnetometer samples
// by robust non-linear least squares; the centre is the hard-iron offset to subtract.
//
// Units and frames: samples in microtesla (uT) in the magnetometer's own sensor frame; the
// centre is in the same frame, the radius is the local field strength in uT. Residual of a
// sample p: |p - centre| - radius, in uT.
// Thread-safety: Fit() is const and keeps no state; one instance may be shared by threads.
// Edges: fewer than `min_samples` finite samples, samples spread along a line or a plane (the
// sphere is then not determined), a solver failure or a rank-deficient covariance give an
// error status with the reason. Soft-iron (ellipsoid) distortion is not modelled.

#include <Eigen/Core>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::calibration {

struct SphereFitResult {
  Eigen::Vector3d centre_ut = Eigen::Vector3d::Zero();  // Hard-iron offset, uT.
  double radius_ut = 0.0;                               // Field strength, uT.
  double rms_residual_ut = 0.0;         // RMS of |p - centre| - radius over all samples, uT.
  double inlier_rms_residual_ut = 0.0;  // Same over inliers (|residual| <= inlier threshold).
  int num_samples = 0;                  // Finite samples used.
  int num_inliers = 0;
  int iterations = 0;  // Solver iterations.
  // Covariance of centre_ut, uT^2, scaled by the inliers' residual variance.
  Eigen::Matrix3d centre_covariance_ut2 = Eigen::Matrix3d::Zero();
};

class SphereFitter {
 public:
  enum class Loss {
    kTrivial,  // Plain least squares; outliers pull the fit.
    kHuber,    // Quadratic below loss_scale_ut, linear above.
    kCauchy,   // Log-like above loss_scale_ut; strongest outlier rejection of the three.
  };

  struct Options {
    Loss loss = Loss::kCauchy;
    // Residual where the robust loss bends, uT, (0, 1000]. About 2-3x the sample noise.
    double loss_scale_ut = 2.0;
    // Residual magnitude counted as inlier in the result, uT, (0, 1000].
    double inlier_threshold_ut = 5.0;
    // Fewest finite samples accepted, [5, 1000000]. Four determine a sphere; more average noise.
    int min_samples = 20;
    // Smallest accepted ratio of the samples' spread along their thinnest axis to the widest
    // (square root of the eigenvalue ratio of their covariance), (0, 1). Below: line or plane.
    double min_spread_ratio = 0.1;
    // Levenberg-Marquardt iteration cap, [1, 1000].
    int max_iterations = 100;
    // Relative cost change at which the solver stops, (0, 1e-2].
    double function_tolerance = 1e-10;

    core::Status Validate() const;
  };

  // Fails with the reason when `options` is invalid.
  static core::StatusOr<SphereFitter> Create(const Options& options);

  // Fits a sphere to `samples_ut`; non-finite samples are dropped.
  core::StatusOr<SphereFitResult> Fit(const std::vector<Eigen::Vector3d>& samples_ut) const;

  const Options& options() const { return options_; }

 private:
  explicit SphereFitter(const Options& options) : options_(options) {}

  Options options_;
};

}  // namespace autopilot::calibration
