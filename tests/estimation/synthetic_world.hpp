#pragma once
// Test helper: a 2D world of line segments and the exact range along a ray, for synthetic scans.

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <vector>

namespace autopilot::estimation::testing {

struct Segment {
  Eigen::Vector2d a;
  Eigen::Vector2d b;
};

// The four sides of the axis-aligned box [x0, x1] x [y0, y1].
inline void AddBox(std::vector<Segment>& s, double x0, double y0, double x1, double y1) {
  s.push_back({{x0, y0}, {x1, y0}});
  s.push_back({{x1, y0}, {x1, y1}});
  s.push_back({{x1, y1}, {x0, y1}});
  s.push_back({{x0, y1}, {x0, y0}});
}

// Distance from `o` along the ray at `angle_rad` to the nearest segment; infinity when none.
inline double RayCast(const std::vector<Segment>& world, const Eigen::Vector2d& o,
                      double angle_rad) {
  const Eigen::Vector2d d(std::cos(angle_rad), std::sin(angle_rad));
  double best = std::numeric_limits<double>::infinity();
  for (const Segment& seg : world) {
    const Eigen::Vector2d e = seg.b - seg.a;
    const double den = d.x() * e.y() - d.y() * e.x();
    if (std::abs(den) < 1e-12) continue;
    const Eigen::Vector2d w = seg.a - o;
    const double t = (w.x() * e.y() - w.y() * e.x()) / den;
    const double u = (w.x() * d.y() - w.y() * d.x()) / den;
    if (t > 0.0 && u >= 0.0 && u <= 1.0) best = std::min(best, t);
  }
  return best;
}

// A 16 m x 9 m room with a corridor stub and boxes; no symmetry that would alias a scan.
inline std::vector<Segment> Room() {
  std::vector<Segment> s;
  AddBox(s, -8.0, -4.0, 8.0, 5.0);
  AddBox(s, -1.0, -0.8, 0.6, 0.9);
  AddBox(s, 4.5, 2.5, 5.3, 3.6);
  AddBox(s, -5.5, -3.0, -4.6, -2.2);
  AddBox(s, 2.0, -3.2, 2.4, -2.5);
  s.push_back({{-8.0, 1.0}, {-6.5, 1.8}});
  return s;
}

}  // namespace autopilot::estimation::testing
