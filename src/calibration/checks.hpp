#pragma once
// Private helpers of the calibration cores: option range checks and the numbers in their reasons.

#include <cmath>
#include <cstdio>
#include <string>

namespace autopilot::calibration::internal {

inline bool InRange(double v, double lo, double hi) {
  return std::isfinite(v) && v >= lo && v <= hi;
}

inline std::string FormatFixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

}  // namespace autopilot::calibration::internal
