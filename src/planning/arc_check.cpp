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

// From the footprint's front edge (x = front, |y| <= half_width) to a base_link point in the
// zone ahead of it (x in [front, front + max_m], |y| <= half); max_m outside the zone.
double FrontDistance(double bx, double by, double half, double max_m,
                     const ChassisFootprint& footprint) {
  const double x0 = footprint.front_m;
  if (bx < x0 || bx > x0 + max_m || std::abs(by) > half) return max_m;
  const double ey = std::max(0.0, std::abs(by) - footprint.half_width_m);
  return std::min(max_m, std::hypot(bx - x0, ey));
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

double ForwardClearance(const mapping::Costmap2d& costmap, const PathPose& pose, double band_m,
                        double max_m, const ChassisFootprint& footprint) {
  if (!std::isfinite(pose.x_m) || !std::isfinite(pose.y_m) || !std::isfinite(pose.yaw_rad) ||
      !(max_m > 0) || !(band_m >= 0) || costmap.cells.empty() || !(costmap.resolution_m > 0)) {
    return 0.0;
  }
  const double c = std::cos(pose.yaw_rad);
  const double sn = std::sin(pose.yaw_rad);
  const double half = footprint.half_width_m + band_m;
  // The zone ahead of the front edge, in base_link: x in [front, front + max_m], |y| <= half.
  const double x0 = footprint.front_m, x1 = footprint.front_m + max_m;
  double lo_x = 1e300, lo_y = 1e300, hi_x = -1e300, hi_y = -1e300;
  for (const double bx : {x0, x1}) {
    for (const double by : {-half, half}) {
      const double mx = pose.x_m + c * bx - sn * by;
      const double my = pose.y_m + sn * bx + c * by;
      lo_x = std::min(lo_x, mx);
      hi_x = std::max(hi_x, mx);
      lo_y = std::min(lo_y, my);
      hi_y = std::max(hi_y, my);
    }
  }
  const double r = costmap.resolution_m;
  const int col0 = std::max(0, static_cast<int>(std::floor((lo_x - costmap.origin_x_m) / r)));
  const int col1 =
      std::min(costmap.width - 1, static_cast<int>(std::floor((hi_x - costmap.origin_x_m) / r)));
  const int row0 = std::max(0, static_cast<int>(std::floor((lo_y - costmap.origin_y_m) / r)));
  const int row1 =
      std::min(costmap.height - 1, static_cast<int>(std::floor((hi_y - costmap.origin_y_m) / r)));
  double best = max_m;
  for (int row = row0; row <= row1; ++row) {
    for (int col = col0; col <= col1; ++col) {
      if (costmap.AtCell(col, row) != mapping::Costmap2d::kLethal) continue;
      const double dx = costmap.CellCentreX(col) - pose.x_m;
      const double dy = costmap.CellCentreY(row) - pose.y_m;
      best = std::min(best,
                      FrontDistance(c * dx + sn * dy, -sn * dx + c * dy, half, max_m, footprint));
    }
  }
  return best;
}

double ForwardClearance(const std::vector<Eigen::Vector2d>& points_base, double band_m,
                        double max_m, const ChassisFootprint& footprint) {
  if (!(max_m > 0) || !(band_m >= 0)) return 0.0;
  const double half = footprint.half_width_m + band_m;
  double best = max_m;
  for (const Eigen::Vector2d& p : points_base) {
    if (p.allFinite()) best = std::min(best, FrontDistance(p.x(), p.y(), half, max_m, footprint));
  }
  return best;
}

}  // namespace autopilot::planning
