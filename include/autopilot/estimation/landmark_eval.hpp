#pragma once
// Offline evaluation of the landmark EKF on a dataset folder (the thesis's simulation layout),
// behind `autopilot eval landmarks --dir DIR [--out est.csv]`.
//
// Layout of DIR:
//   inputs_measurements.csv  t_s,v_mps,om_radps,r0_m,...,rN_m,b0_rad,...,bN_rad
//                            (column r<k>_m / b<k>_rad is landmark id k; NaN or empty = none)
//   landmarks.csv            id,x_m,y_m (every id used by a column must be listed)
//   params.csv               name,value rows: x_init,y_init,th_init,d,v_var,om_var,r_var,b_var;
//                            optional x_init_var,y_init_var,th_init_var (m^2, rad^2; default
//                            1e-4, 1e-4, 1e-4). Unknown or repeated names are errors.
//   ground_truth.csv         optional, t_s,x_m,y_m,theta_rad, one row per input row, same t_s.
// Row 0 sets the time origin (no prediction); row k predicts from t_{k-1} to t_k with row k's
// inputs, then fuses row k's measurements. t_s must increase strictly; inputs must be finite.
// Output est.csv: t_s,x_m,y_m,theta_rad,var_x_m2,var_y_m2,var_theta_rad2 (one row per input row).
// Thread-safety: reentrant (no shared state). Edges: a missing or malformed file prints
// "error: <file>:<line>: <reason>" and returns non-zero; nothing throws.

#include <ostream>
#include <string>

#include "autopilot/core/status.hpp"

namespace autopilot::estimation {

struct LandmarkEvalResult {
  int rows = 0;
  long long updates = 0;          // Range/bearing pairs fused.
  long long missing = 0;          // Pairs with no measurement (NaN or empty).
  long long updates_skipped = 0;  // Pairs present but rejected by the filter.
  bool has_ground_truth = false;
  double rmse_pos_m = 0.0;   // Over all rows; only with ground truth.
  double rmse_th_rad = 0.0;  // Wrapped heading error; only with ground truth.
  double mean_nees = 0.0;    // Average NEES (3 DoF) over all rows; only with ground truth.
};

// Runs the filter over DIR; writes est.csv to out_csv unless it is empty.
core::StatusOr<LandmarkEvalResult> RunLandmarkEval(const std::string& dir,
                                                   const std::string& out_csv);

// CLI entry: prints a summary to `out` (RMSEs and last line
// "rmse_pos_m=<v> rmse_th_rad=<v>" with ground truth) and returns 0, or prints
// "error: ..." and returns 1.
int EvalLandmarks(const std::string& dir, const std::string& out_csv, std::ostream& out);

}  // namespace autopilot::estimation
