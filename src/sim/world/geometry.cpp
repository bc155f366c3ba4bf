#include <algorithm>
#include <cmath>

#include "world_static.hpp"

namespace autopilot::sim {

double PointSegmentDistanceSq(Point2 p, Point2 a, Point2 b) {
  const Point2 ab = Sub(b, a);
  const Point2 ap = Sub(p, a);
  const double len_sq = Dot(ab, ab);
  double t = len_sq > 0.0 ? Dot(ap, ab) / len_sq : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const Point2 d = Sub(ap, Scale(ab, t));
  return Dot(d, d);
}

namespace {
int Orientation(Point2 a, Point2 b, Point2 c) {
  const double v = Cross(Sub(b, a), Sub(c, a));
  return (v > 0.0) - (v < 0.0);
}
bool OnSegment(Point2 a, Point2 b, Point2 p) {
  return std::min(a.x_m, b.x_m) <= p.x_m && p.x_m <= std::max(a.x_m, b.x_m) &&
         std::min(a.y_m, b.y_m) <= p.y_m && p.y_m <= std::max(a.y_m, b.y_m);
}
}  // namespace

bool SegmentsIntersect(Point2 a, Point2 b, Point2 c, Point2 d) {
  const int o1 = Orientation(a, b, c);
  const int o2 = Orientation(a, b, d);
  const int o3 = Orientation(c, d, a);
  const int o4 = Orientation(c, d, b);
  if (o1 != o2 && o3 != o4) return true;
  return (o1 == 0 && OnSegment(a, b, c)) || (o2 == 0 && OnSegment(a, b, d)) ||
         (o3 == 0 && OnSegment(c, d, a)) || (o4 == 0 && OnSegment(c, d, b));
}

bool PointInPolygon(Point2 p, const std::vector<Point2>& ring) {
  bool inside = false;
  const std::size_t n = ring.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Point2 a = ring[i];
    const Point2 b = ring[j];
    if ((a.y_m > p.y_m) != (b.y_m > p.y_m)) {
      const double x = a.x_m + (p.y_m - a.y_m) * (b.x_m - a.x_m) / (b.y_m - a.y_m);
      if (p.x_m < x) inside = !inside;
    }
  }
  return inside;
}

bool PolygonsOverlap(const std::vector<Point2>& a, const std::vector<Point2>& b) {
  if (a.size() < 3 || b.size() < 3) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Point2 a0 = a[i];
    const Point2 a1 = a[(i + 1) % a.size()];
    for (std::size_t j = 0; j < b.size(); ++j) {
      if (SegmentsIntersect(a0, a1, b[j], b[(j + 1) % b.size()])) return true;
    }
  }
  return PointInPolygon(a[0], b) || PointInPolygon(b[0], a);
}

bool PolygonCircleOverlap(const std::vector<Point2>& ring, Point2 c, double r) {
  if (ring.size() < 3) return false;
  if (PointInPolygon(c, ring)) return true;
  for (std::size_t i = 0; i < ring.size(); ++i) {
    if (PointSegmentDistanceSq(c, ring[i], ring[(i + 1) % ring.size()]) < r * r) return true;
  }
  return false;
}

double RaySegment(Point2 p, Point2 d, Point2 a, Point2 b) {
  const Point2 e = Sub(b, a);
  const double denom = Cross(d, e);
  if (std::abs(denom) < 1e-12) return -1.0;  // parallel: a grazing ray sees the next edge
  const Point2 ap = Sub(a, p);
  const double t = Cross(ap, e) / denom;
  const double u = Cross(ap, d) / denom;
  if (t < 0.0 || u < 0.0 || u > 1.0) return -1.0;
  return t;
}

double RayCircle(Point2 p, Point2 d, Point2 c, double r) {
  const Point2 pc = Sub(p, c);
  const double b = Dot(pc, d);
  const double cc = Dot(pc, pc) - r * r;
  const double disc = b * b - cc;
  if (disc < 0.0) return -1.0;
  const double s = std::sqrt(disc);
  const double t0 = -b - s;
  if (t0 >= 0.0) return t0;
  const double t1 = -b + s;
  return t1 >= 0.0 ? t1 : -1.0;
}

std::vector<Point2> Rectangle(Point2 c, double yaw_rad, double length_m, double width_m) {
  const Point2 u{std::cos(yaw_rad) * 0.5 * length_m, std::sin(yaw_rad) * 0.5 * length_m};
  const Point2 v{-std::sin(yaw_rad) * 0.5 * width_m, std::cos(yaw_rad) * 0.5 * width_m};
  return {Sub(Sub(c, u), v), Sub(Add(c, u), v), Add(Add(c, u), v), Add(Sub(c, u), v)};
}

double SignedArea(const std::vector<Point2>& ring) {
  double a = 0.0;
  for (std::size_t i = 0; i < ring.size(); ++i) {
    a += Cross(ring[i], ring[(i + 1) % ring.size()]);
  }
  return 0.5 * a;
}

bool GridShape::CellOf(double x_m, double y_m, int* ix, int* iy) const {
  const double fx = (x_m - origin_x_m) / cell_m;
  const double fy = (y_m - origin_y_m) / cell_m;
  if (!(fx >= 0.0 && fy >= 0.0 && fx < nx && fy < ny)) return false;  // also rejects NaN
  *ix = static_cast<int>(fx);
  *iy = static_cast<int>(fy);
  return true;
}

std::string ToLower(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

}  // namespace autopilot::sim
