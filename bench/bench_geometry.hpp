#pragma once
// Synthetic scenes of the benchmarks: the distance along a ray to a wall segment.

#include <cmath>
#include <limits>

namespace autopilot::bench {

struct Segment {
  double ax, ay, bx, by;  // end points, m
};

// Distance from (x, y) along the unit direction (dx, dy) to `s`; infinity when the ray misses.
inline double RayToSegmentM(double x, double y, double dx, double dy, const Segment& s) {
  const double ex = s.bx - s.ax;
  const double ey = s.by - s.ay;
  const double den = dx * ey - dy * ex;
  if (std::abs(den) < 1e-12) return std::numeric_limits<double>::infinity();
  const double t = ((s.ax - x) * ey - (s.ay - y) * ex) / den;
  const double u = ((s.ax - x) * dy - (s.ay - y) * dx) / den;
  return t > 0 && u >= 0 && u <= 1 ? t : std::numeric_limits<double>::infinity();
}

}  // namespace autopilot::bench
