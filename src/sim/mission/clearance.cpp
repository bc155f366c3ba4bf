#include "autopilot/sim/clearance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace autopilot::sim {
namespace {

using Vec2 = Eigen::Vector2d;

double SegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double n = ab.squaredNorm();
  const double t = n > 0 ? std::clamp((p - a).dot(ab) / n, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

bool SegmentsCross(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const auto cross = [](const Vec2& u, const Vec2& v) { return u.x() * v.y() - u.y() * v.x(); };
  const double d1 = cross(b - a, c - a);
  const double d2 = cross(b - a, d - a);
  const double d3 = cross(d - c, a - c);
  const double d4 = cross(d - c, b - c);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0));
}

bool InsideRing(const Vec2& p, const std::vector<Vec2>& ring) {
  bool in = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
    if ((ring[i].y() > p.y()) != (ring[j].y() > p.y()) &&
        p.x() < (ring[j].x() - ring[i].x()) * (p.y() - ring[i].y()) / (ring[j].y() - ring[i].y()) +
                    ring[i].x()) {
      in = !in;
    }
  }
  return in;
}

// Distance between two closed polygons; 0 when they touch or overlap.
double RingDistance(const std::vector<Vec2>& a, const std::vector<Vec2>& b) {
  if (a.empty() || b.empty()) return std::numeric_limits<double>::infinity();
  if (InsideRing(a[0], b) || InsideRing(b[0], a)) return 0.0;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Vec2& p = a[i];
    const Vec2& q = a[(i + 1) % a.size()];
    for (std::size_t j = 0; j < b.size(); ++j) {
      const Vec2& r = b[j];
      const Vec2& s = b[(j + 1) % b.size()];
      if (SegmentsCross(p, q, r, s)) return 0.0;
      best = std::min({best, SegmentDistance(p, r, s), SegmentDistance(q, r, s),
                       SegmentDistance(r, p, q), SegmentDistance(s, p, q)});
    }
  }
  return best;
}

}  // namespace

Clearance::Clearance(World world, const VehicleOptions& vehicle)
    : world_(std::move(world)), v_(vehicle) {
  for (const Solid& s : world_.solids()) {
    SolidBox b;
    b.lo = Vec2::Constant(std::numeric_limits<double>::infinity());
    b.hi = -b.lo;
    for (const Point2& p : s.ring) {
      b.ring.emplace_back(p.x_m, p.y_m);
      b.lo = b.lo.cwiseMin(b.ring.back());
      b.hi = b.hi.cwiseMax(b.ring.back());
    }
    solids_.push_back(std::move(b));
  }
}

double Clearance::At(double x, double y, double yaw, double t_s, bool yielding, double margin_m,
                     double pass_margin_m) {
  const Vec2 u(std::cos(yaw), std::sin(yaw));
  const Vec2 n(-u.y(), u.x());
  const Vec2 c = Vec2(x, y) + u * (0.5 * v_.length_m - v_.rear_overhang_m);
  if (yielding) {
    Circle k;
    k.centre = {c.x(), c.y()};
    const double circumscribed = 0.5 * std::hypot(v_.length_m, v_.width_m);
    k.radius_m = circumscribed + margin_m;
    world_.SetKeepOut(k, pass_margin_m > 0.0 ? circumscribed + pass_margin_m : 0.0);
  }
  if (t_s > world_.time_s()) world_.Step(t_s - world_.time_s());
  const double hl = 0.5 * v_.length_m;
  const double hw = 0.5 * v_.width_m;
  const std::vector<Vec2> fp = {c + u * hl + n * hw, c - u * hl + n * hw, c - u * hl - n * hw,
                                c + u * hl - n * hw};
  constexpr double kRange = 5.0;
  double best = kRange;
  for (const SolidBox& b : solids_) {
    if (c.x() < b.lo.x() - kRange || c.x() > b.hi.x() + kRange || c.y() < b.lo.y() - kRange ||
        c.y() > b.hi.y() + kRange) {
      continue;
    }
    best = std::min(best, RingDistance(fp, b.ring));
  }
  const auto circle = [&](const Circle& k) {
    const Vec2 p(k.centre.x_m, k.centre.y_m);
    if ((p - c).norm() > kRange + 1.0) return;
    double d = InsideRing(p, fp) ? 0.0 : std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < fp.size(); ++i)
      d = std::min(d, SegmentDistance(p, fp[i], fp[(i + 1) % fp.size()]));
    best = std::min(best, std::max(0.0, d - k.radius_m));
  };
  for (const Circle& k : world_.bins()) circle(k);
  for (const Circle& k : world_.pedestrians()) circle(k);
  return best;
}

}  // namespace autopilot::sim
