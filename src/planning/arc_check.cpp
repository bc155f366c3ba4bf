#include "autopilot/planning/arc_check.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace autopilot::planning {
namespace {

struct Local {
  double x, y;
  bool centreline;
};

// The footprint's test points in base_link: its centreline every ~5 cm and its outline every
// ~10 cm.
std::vector<Local> TestPoints(const ChassisFootprint& f) {
  std::vector<Local> pts;
  const double c0 = -f.rear_m + f.half_width_m;
  const double c1 = f.front_m - f.half_width_m;
  if (c1 <= c0) {
    pts.push_back({0.5 * (f.front_m - f.rear_m), 0.0, true});
  } else {
    const int n = std::max(1, static_cast<int>(std::ceil((c1 - c0) / 0.05)));
    for (int i = 0; i <= n; ++i) pts.push_back({c0 + (c1 - c0) * i / n, 0.0, true});
  }
  const double len = f.front_m + f.rear_m;
  const int nl = std::max(1, static_cast<int>(std::ceil(len / 0.1)));
  for (int i = 0; i <= nl; ++i) {
    const double x = -f.rear_m + len * i / nl;
    pts.push_back({x, f.half_width_m, false});
    pts.push_back({x, -f.half_width_m, false});
  }
  const int nw = std::max(1, static_cast<int>(std::ceil(2.0 * f.half_width_m / 0.1)));
  for (int i = 1; i < nw; ++i) {
    const double y = -f.half_width_m + 2.0 * f.half_width_m * i / nw;
    pts.push_back({f.front_m, y, false});
    pts.push_back({-f.rear_m, y, false});
  }
  return pts;
}

// How many test points touch an obstacle at this pose.
int Touching(const mapping::Costmap2d& g, const std::vector<Local>& pts, double x, double y,
             double yaw) {
  const double c = std::cos(yaw);
  const double s = std::sin(yaw);
  int n = 0;
  for (const Local& p : pts) {
    const std::uint8_t v = g.At(x + c * p.x - s * p.y, y + s * p.x + c * p.y);
    if (v == mapping::Costmap2d::kLethal || (p.centreline && v == mapping::Costmap2d::kInscribed))
      ++n;
  }
  return n;
}

}  // namespace

double ArcFreeDistance(const mapping::Costmap2d& costmap, const PathPose& pose, double curvature,
                       double max_m, bool forward, const ChassisFootprint& footprint,
                       double step_m) {
  if (!std::isfinite(pose.x_m) || !std::isfinite(pose.y_m) || !std::isfinite(pose.yaw_rad) ||
      !std::isfinite(curvature) || !(max_m > 0) || costmap.cells.empty()) {
    return 0.0;
  }
  step_m = std::clamp(step_m, 0.005, 0.5);
  // The controller calls this at 50 Hz with one footprint: its test points are built once.
  thread_local ChassisFootprint cached_for{-1.0, -1.0, -1.0};
  thread_local std::vector<Local> pts;
  if (footprint.rear_m != cached_for.rear_m || footprint.front_m != cached_for.front_m ||
      footprint.half_width_m != cached_for.half_width_m) {
    pts = TestPoints(footprint);
    cached_for = footprint;
  }
  const double dir = forward ? 1.0 : -1.0;
  double prev = 0.0;
  int at_start = -1;
  for (double s = 0.0;; s = std::min(max_m, s + step_m)) {
    const double d = dir * s;
    const double dyaw = curvature * d;
    double fwd = d, left = 0.5 * d * dyaw;
    if (std::abs(dyaw) > 1e-9) {
      fwd = std::sin(dyaw) / curvature;
      left = (1.0 - std::cos(dyaw)) / curvature;
    }
    const double c = std::cos(pose.yaw_rad);
    const double sn = std::sin(pose.yaw_rad);
    const double x = pose.x_m + c * fwd - sn * left;
    const double y = pose.y_m + sn * fwd + c * left;
    const int n = Touching(costmap, pts, x, y, pose.yaw_rad + dyaw);
    if (at_start < 0) {
      at_start = n;
    } else if (n > at_start) {
      return prev;
    }
    prev = s;
    if (s >= max_m) return max_m;
  }
}

}  // namespace autopilot::planning
