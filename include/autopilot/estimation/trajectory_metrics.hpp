#pragma once
// Trajectory error metrics of an estimate against ground truth: absolute trajectory error (ATE,
// position at the same times, no alignment: both are in the site's map frame) and relative pose
// error (RPE, motion over a fixed time step, after Sturm et al. 2012), plus the raw GNSS error
// against the same truth as the baseline the estimator must beat.
// Units: seconds, metres, radians; times in microseconds of the run's clock.
// Thread-safety: plain functions and values.
// Edges: a truth sample outside the estimate's span, or in a gap of it longer than
// `max_gap_s`, is not scored; no scored sample gives count = 0 and NaN figures.

#include <cstdint>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::estimation {

struct PoseSample {
  core::TimeUs t_us = 0;
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  bool valid = true;  // estimate: converged
};

struct ErrorStats {
  std::int64_t count = 0;
  double rmse = 0.0;
  double mean = 0.0;
  double p50 = 0.0;
  double p95 = 0.0;
  double max = 0.0;
};
ErrorStats Summarize(std::vector<double> errors);

struct TrajectoryMetricsOptions {
  double max_gap_s = 0.5;    // longest estimate gap interpolated across, s
  double rpe_delta_s = 1.0;  // RPE time step, s
  double from_s = 0.0;       // score truth samples in [from_s, to_s] only, s
  double to_s = 1e18;
};

struct TrajectoryMetrics {
  ErrorStats ate_m;        // position error at truth times, m
  ErrorStats ate_yaw_rad;  // |heading error|, rad
  ErrorStats rpe_trans_m;  // translation error of the motion over rpe_delta_s, m
  ErrorStats rpe_yaw_rad;  // rotation error of the same, rad
  std::int64_t truth_samples = 0;
  std::int64_t invalid_estimates = 0;  // truth samples whose estimate was not valid
};

// `estimate` and `truth` sorted by time; invalid estimate samples are counted, not scored.
TrajectoryMetrics CompareTrajectories(const std::vector<PoseSample>& estimate,
                                      const std::vector<PoseSample>& truth,
                                      const TrajectoryMetricsOptions& options);

// Position errors of fixes (x, y = the fix in the map frame) against truth at their sample
// times, over the same window; the raw-GNSS baseline.
ErrorStats CompareFixes(const std::vector<PoseSample>& fixes, const std::vector<PoseSample>& truth,
                        const TrajectoryMetricsOptions& options);

// The three trajectories of an `autopilot sim` log: POSE_ESTIMATE, SIM_TRUTH, GNSS_FIX.
struct LoggedTrajectories {
  std::vector<PoseSample> estimate;
  std::vector<PoseSample> truth;
  std::vector<PoseSample> fixes;
};
core::StatusOr<LoggedTrajectories> ReadLoggedTrajectories(const std::string& log_path);

}  // namespace autopilot::estimation
