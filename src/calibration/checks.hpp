#pragma once
// Private helpers of the calibration cores: option range checks and the numbers in their reasons.

#include <cmath>

#include "autopilot/core/format.hpp"

namespace autopilot::calibration::internal {

inline bool InRange(double v, double lo, double hi) {
  return std::isfinite(v) && v >= lo && v <= hi;
}

using core::FormatFixed;

}  // namespace autopilot::calibration::internal
