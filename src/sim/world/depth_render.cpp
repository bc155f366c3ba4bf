#include "autopilot/sim/depth_render.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace autopilot::sim {
namespace {

struct V3 {
  double x, y, z;
};

struct Prism {
  std::vector<Point2> ring;
  double height_m;
  double lo_x, lo_y, hi_x, hi_y;
};

bool InsideRing(double x, double y, const std::vector<Point2>& ring) {
  bool in = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
    const Point2& a = ring[i];
    const Point2& b = ring[j];
    if ((a.y_m > y) != (b.y_m > y) && x < (b.x_m - a.x_m) * (y - a.y_m) / (b.y_m - a.y_m) + a.x_m) {
      in = !in;
    }
  }
  return in;
}

// Nearest t > 0 where o + t d meets the prism (sides below its top, or its top), +inf if none.
double HitPrism(const V3& o, const V3& d, const Prism& p) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < p.ring.size(); ++i) {
    const Point2& a = p.ring[i];
    const Point2& b = p.ring[(i + 1) % p.ring.size()];
    const double ex = b.x_m - a.x_m, ey = b.y_m - a.y_m;
    const double den = d.x * ey - d.y * ex;
    if (std::abs(den) < 1e-12) continue;
    const double wx = a.x_m - o.x, wy = a.y_m - o.y;
    const double t = (wx * ey - wy * ex) / den;
    const double s = (wx * d.y - wy * d.x) / den;
    if (t <= 0 || s < 0 || s > 1 || t >= best) continue;
    const double z = o.z + t * d.z;
    if (z >= 0.0 && z <= p.height_m) best = t;
  }
  // The top, seen from above.
  if (d.z < 0 && o.z > p.height_m) {
    const double t = (p.height_m - o.z) / d.z;
    if (t > 0 && t < best && InsideRing(o.x + t * d.x, o.y + t * d.y, p.ring)) best = t;
  }
  return best;
}

double HitCylinder(const V3& o, const V3& d, const Circle& c) {
  const double fx = o.x - c.centre.x_m, fy = o.y - c.centre.y_m;
  const double a = d.x * d.x + d.y * d.y;
  double best = std::numeric_limits<double>::infinity();
  if (a > 1e-12) {
    const double b = 2 * (fx * d.x + fy * d.y);
    const double q = fx * fx + fy * fy - c.radius_m * c.radius_m;
    const double disc = b * b - 4 * a * q;
    if (disc >= 0) {
      const double t = (-b - std::sqrt(disc)) / (2 * a);
      const double z = o.z + t * d.z;
      if (t > 0 && z >= 0 && z <= c.height_m) best = t;
    }
  }
  if (d.z < 0 && o.z > c.height_m) {
    const double t = (c.height_m - o.z) / d.z;
    const double x = o.x + t * d.x - c.centre.x_m, y = o.y + t * d.y - c.centre.y_m;
    if (t > 0 && t < best && x * x + y * y <= c.radius_m * c.radius_m) best = t;
  }
  return best;
}

}  // namespace

DepthImage RenderDepth(const World& world, const DepthCameraPose& pose, const DepthCameraModel& cam,
                       std::mt19937_64* rng) {
  DepthImage img;
  img.width = std::max(0, cam.width);
  img.height = std::max(0, cam.height);
  img.depth_m.assign(static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height),
                     0.0f);
  if (img.depth_m.empty() || !(cam.fx_px > 0) || !(cam.fy_px > 0)) return img;
  const double reach = cam.max_range_m * 1.5;  // a ray's horizontal reach at the image corners
  // The solids and circles within reach of the camera.
  std::vector<Prism> prisms;
  for (const Solid& s : world.solids()) {
    Prism p{s.ring, s.height_m, 1e300, 1e300, -1e300, -1e300};
    for (const Point2& q : s.ring) {
      p.lo_x = std::min(p.lo_x, q.x_m);
      p.lo_y = std::min(p.lo_y, q.y_m);
      p.hi_x = std::max(p.hi_x, q.x_m);
      p.hi_y = std::max(p.hi_y, q.y_m);
    }
    if (p.hi_x < pose.x_m - reach || p.lo_x > pose.x_m + reach || p.hi_y < pose.y_m - reach ||
        p.lo_y > pose.y_m + reach) {
      continue;
    }
    prisms.push_back(std::move(p));
  }
  std::vector<Circle> circles;
  for (const auto* set : {&world.bins(), &world.pedestrians()}) {
    for (const Circle& c : *set) {
      if (std::hypot(c.centre.x_m - pose.x_m, c.centre.y_m - pose.y_m) < reach + c.radius_m)
        circles.push_back(c);
    }
  }
  // Optical axes in the map frame: forward f (yaw, pitched down), right r, down w.
  const double cy = std::cos(pose.yaw_rad), sy = std::sin(pose.yaw_rad);
  const double cp = std::cos(pose.pitch_rad), sp = std::sin(pose.pitch_rad);
  const V3 f{cy * cp, sy * cp, -sp};
  const V3 r{sy, -cy, 0.0};
  const V3 w{-cy * sp, -sy * sp, -cp};
  const V3 o{pose.x_m, pose.y_m, pose.z_m};
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      const double a = (u - cam.cx_px) / cam.fx_px;
      const double b = (v - cam.cy_px) / cam.fy_px;
      // Ray with unit optical z: depth (optical z) equals the ray parameter t.
      const V3 d{f.x + a * r.x + b * w.x, f.y + a * r.y + b * w.y, f.z + a * r.z + b * w.z};
      double t = std::numeric_limits<double>::infinity();
      if (d.z < 0) t = -o.z / d.z;  // the ground
      for (const Prism& p : prisms) t = std::min(t, HitPrism(o, d, p));
      for (const Circle& c : circles) t = std::min(t, HitCylinder(o, d, c));
      if (!(t >= cam.min_range_m && t <= cam.max_range_m)) continue;
      if (rng != nullptr) t += cam.noise_per_m2 * t * t * n01(*rng);
      img.depth_m[static_cast<std::size_t>(v) * static_cast<std::size_t>(img.width) +
                  static_cast<std::size_t>(u)] = static_cast<float>(t);
    }
  }
  return img;
}

}  // namespace autopilot::sim
