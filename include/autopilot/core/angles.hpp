#pragma once
// Angle helpers shared by the estimators. Header-only, standard library only.
// Thread-safety: pure functions.

#include <cmath>
#include <numbers>

namespace autopilot::core {

// `a_rad` wrapped into (-pi, pi]: std::remainder gives [-pi, pi], and -pi is folded onto +pi so
// that one heading has one value. Exact (std::remainder rounds nothing); a non-finite input
// (NaN, +-inf) is returned as it is.
inline double WrapAngleRad(double a_rad) {
  if (!std::isfinite(a_rad)) return a_rad;
  a_rad = std::remainder(a_rad, 2.0 * std::numbers::pi);
  if (a_rad <= -std::numbers::pi) a_rad += 2.0 * std::numbers::pi;
  return a_rad;
}

}  // namespace autopilot::core
