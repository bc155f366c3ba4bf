#include "autopilot/planning/path_smoothing.hpp"

#include <algorithm>
#include <cmath>

namespace autopilot::planning {
namespace {

constexpr double kCollinearRad = M_PI / 180.0;

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// The vertices where the direction changes by more than kCollinearRad (and the two ends).
std::vector<Eigen::Vector2d> Corners(const std::vector<Eigen::Vector2d>& line) {
  std::vector<Eigen::Vector2d> pts;
  for (const Eigen::Vector2d& p : line) {
    if (pts.empty() || (p - pts.back()).norm() > 1e-6) pts.push_back(p);
  }
  if (pts.size() < 3) return pts;
  std::vector<Eigen::Vector2d> out = {pts.front()};
  for (std::size_t i = 1; i + 1 < pts.size(); ++i) {
    const Eigen::Vector2d in = pts[i] - out.back();
    const Eigen::Vector2d next = pts[i + 1] - pts[i];
    const double turn = std::atan2(Cross(in, next), in.dot(next));
    if (std::abs(turn) > kCollinearRad) out.push_back(pts[i]);
  }
  out.push_back(pts.back());
  return out;
}

}  // namespace

std::vector<Eigen::Vector2d> RoundCorners(const std::vector<Eigen::Vector2d>& line, double radius_m,
                                          double step_m) {
  if (line.size() < 3 || !(radius_m > 0.0) || !(step_m > 0.0)) return line;
  const std::vector<Eigen::Vector2d> v = Corners(line);
  if (v.size() < 3) return v;
  std::vector<Eigen::Vector2d> out = {v.front()};
  for (std::size_t i = 1; i + 1 < v.size(); ++i) {
    const Eigen::Vector2d a = v[i - 1], b = v[i], c = v[i + 1];
    const Eigen::Vector2d u = (b - a).normalized();
    const Eigen::Vector2d w = (c - b).normalized();
    const double turn = std::atan2(Cross(u, w), u.dot(w));  // signed, (-pi, pi)
    const double half = 0.5 * std::abs(turn);
    if (std::abs(turn) > M_PI - 1e-3) {  // a reversal: no arc fits
      out.push_back(b);
      continue;
    }
    // Tangent length, at most half of each leg (the neighbouring corner takes the other half).
    const double t =
        std::min({radius_m * std::tan(half), 0.5 * (b - a).norm(), 0.5 * (c - b).norm()});
    const double r = t / std::tan(half);
    const Eigen::Vector2d p0 = b - u * t;
    const Eigen::Vector2d n =
        turn > 0 ? Eigen::Vector2d(-u.y(), u.x()) : Eigen::Vector2d(u.y(), -u.x());
    const Eigen::Vector2d centre = p0 + n * r;
    const int k = std::max(1, static_cast<int>(std::ceil(std::abs(turn) * r / step_m)));
    const Eigen::Vector2d r0 = p0 - centre;
    for (int j = 0; j <= k; ++j) {
      const double a_j = turn * j / k;
      const double cs = std::cos(a_j), sn = std::sin(a_j);
      out.push_back(centre + Eigen::Vector2d(cs * r0.x() - sn * r0.y(), sn * r0.x() + cs * r0.y()));
    }
  }
  out.push_back(v.back());
  return out;
}

}  // namespace autopilot::planning
