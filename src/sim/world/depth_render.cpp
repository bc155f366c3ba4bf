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

// The nearest surface along a ray: distance and what it is (-1 ground, -2 sky, else the index
// into prisms or circles + prisms.size()).
struct Hit {
  double t = std::numeric_limits<double>::infinity();
  int what = -2;
};

// Whether the ray, in plan, enters the prism's bounding box (grown by a micrometre, far more than
// the rounding of a hit point) before `before`: where it does not, no side and no top of the
// prism can be hit nearer than that, and HitPrism need not walk its ring.
bool MayHitBefore(const V3& o, const V3& d, const Prism& p, double before) {
  constexpr double kGrowM = 1e-6;
  double enter = 0.0, leave = before;
  const auto slab = [&](double origin, double dir, double lo, double hi) {
    lo -= kGrowM;
    hi += kGrowM;
    if (dir == 0.0) return origin >= lo && origin <= hi;
    double t0 = (lo - origin) / dir, t1 = (hi - origin) / dir;
    if (t0 > t1) std::swap(t0, t1);
    enter = std::max(enter, t0);
    leave = std::min(leave, t1);
    return enter <= leave;
  };
  return slab(o.x, d.x, p.lo_x, p.hi_x) && slab(o.y, d.y, p.lo_y, p.hi_y);
}

Hit Cast(const V3& o, const V3& d, const std::vector<Prism>& prisms,
         const std::vector<Circle>& circles) {
  Hit h;
  if (d.z < 0) h = {-o.z / d.z, -1};
  for (std::size_t i = 0; i < prisms.size(); ++i) {
    if (!MayHitBefore(o, d, prisms[i], h.t)) continue;
    const double t = HitPrism(o, d, prisms[i]);
    if (t < h.t) h = {t, static_cast<int>(i)};
  }
  for (std::size_t i = 0; i < circles.size(); ++i) {
    const double t = HitCylinder(o, d, circles[i]);
    if (t < h.t) h = {t, static_cast<int>(prisms.size() + i)};
  }
  return h;
}

// A fixed texture: value noise on a 4 cm lattice plus a 20 cm one, in [0, 1].
double Hash(std::int64_t x, std::int64_t y) {
  std::uint64_t h = static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ULL ^
                    (static_cast<std::uint64_t>(y) + 0x632BE59BD9B4E019ULL) * 0xC2B2AE3D27D4EB4FULL;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 32;
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}
double Noise(double u, double v, double cell) {
  const double x = u / cell, y = v / cell;
  const auto ix = static_cast<std::int64_t>(std::floor(x));
  const auto iy = static_cast<std::int64_t>(std::floor(y));
  const double fx = x - static_cast<double>(ix), fy = y - static_cast<double>(iy);
  const double a = Hash(ix, iy), b = Hash(ix + 1, iy), c = Hash(ix, iy + 1),
               e = Hash(ix + 1, iy + 1);
  return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + e * fx) * fy;
}
// Blocky (cells of constant value) noise: corners for feature detectors, like stone and gravel.
double Blocks(double u, double v, double cell) {
  return Hash(static_cast<std::int64_t>(std::floor(u / cell)),
              static_cast<std::int64_t>(std::floor(v / cell)));
}
// A solid texture for vertical faces: blocks of a 3D lattice, so a wall of any orientation cuts
// a non-repeating pattern (a 2D texture on (x + y, z) is stripes on walls along x = -y).
double Blocks3(double x, double y, double z, double cell) {
  const auto i = [&](double c) { return static_cast<std::int64_t>(std::floor(c / cell)); };
  return Hash(i(x) * 73856093 ^ i(z) * 19349663, i(y));
}
double WallTexture(double x, double y, double z) {
  const double c = std::cos(0.7), s = std::sin(0.7);
  return 0.5 * Blocks3(x, y, z, 0.041) + 0.3 * Blocks3(c * x - s * y, s * x + c * y, z, 0.157) +
         0.2 * Noise(x + y, z, 0.6);
}
// Two block lattices at other angles and incommensurate sizes, so no shift of the pattern along
// any direction repeats it (one axis-aligned lattice has the same corners every cell).
double Texture(double u, double v) {
  const auto turned = [&](double a, double cell) {
    const double c = std::cos(a), s = std::sin(a);
    return Blocks(c * u - s * v, s * u + c * v, cell);
  };
  return 0.45 * turned(0.41, 0.029) + 0.35 * turned(1.13, 0.113) + 0.2 * Noise(u, v, 0.5);
}

struct Rgb {
  double r, g, b;
};

// CamVid's class indices (the 11-class SegNet order).
constexpr std::uint8_t kCamVidSky = 0;
constexpr std::uint8_t kCamVidBuilding = 1;
constexpr std::uint8_t kCamVidPole = 2;
constexpr std::uint8_t kCamVidRoad = 3;
constexpr std::uint8_t kCamVidPavement = 4;
constexpr std::uint8_t kCamVidTree = 5;
constexpr std::uint8_t kCamVidCar = 8;
constexpr std::uint8_t kCamVidPedestrian = 9;

// What a camera at `pose` can see within `reach`: the solids as prisms and the bins and
// pedestrians as cylinders, each with what it is.
struct Scene {
  std::vector<Prism> prisms;
  std::vector<HitKind> prism_kinds;
  std::vector<Circle> circles;
  std::vector<HitKind> circle_kinds;
};

Scene Gather(const World& world, const DepthCameraPose& pose, double reach) {
  Scene sc;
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
    sc.prisms.push_back(std::move(p));
    sc.prism_kinds.push_back(s.kind);
  }
  const auto add = [&](const std::vector<Circle>& set, HitKind kind) {
    for (const Circle& c : set) {
      if (std::hypot(c.centre.x_m - pose.x_m, c.centre.y_m - pose.y_m) >= reach + c.radius_m)
        continue;
      sc.circles.push_back(c);
      sc.circle_kinds.push_back(kind);
    }
  };
  add(world.bins(), HitKind::kBin);
  add(world.pedestrians(), HitKind::kPedestrian);
  return sc;
}

// The pixel rays of a camera in the map frame, scaled to unit optical z (a hit's ray parameter
// is its depth): forward f (yaw, pitched down), right r, down w.
struct CameraRays {
  V3 o, f, r, w;
  const DepthCameraModel* cam;
  CameraRays(const DepthCameraPose& pose, const DepthCameraModel& camera) : cam(&camera) {
    const double cy = std::cos(pose.yaw_rad), sy = std::sin(pose.yaw_rad);
    const double cp = std::cos(pose.pitch_rad), sp = std::sin(pose.pitch_rad);
    o = {pose.x_m, pose.y_m, pose.z_m};
    f = {cy * cp, sy * cp, -sp};
    r = {sy, -cy, 0.0};
    w = {-cy * sp, -sy * sp, -cp};
  }
  V3 At(int u, int v) const {
    const double a = (u - cam->cx_px) / cam->fx_px;
    const double b = (v - cam->cy_px) / cam->fy_px;
    return {f.x + a * r.x + b * w.x, f.y + a * r.y + b * w.y, f.z + a * r.z + b * w.z};
  }
};

}  // namespace

DepthImage RenderDepth(const World& world, const DepthCameraPose& pose, const DepthCameraModel& cam,
                       std::mt19937_64* rng) {
  DepthImage img;
  img.width = std::max(0, cam.width);
  img.height = std::max(0, cam.height);
  img.depth_m.assign(static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height),
                     0.0f);
  if (img.depth_m.empty() || !(cam.fx_px > 0) || !(cam.fy_px > 0)) return img;
  // A ray's horizontal reach at the image corners.
  const Scene sc = Gather(world, pose, cam.max_range_m * 1.5);
  const CameraRays rays(pose, cam);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      double t = Cast(rays.o, rays.At(u, v), sc.prisms, sc.circles).t;
      if (!(t >= cam.min_range_m && t <= cam.max_range_m)) continue;
      if (rng != nullptr) t += cam.noise_per_m2 * t * t * n01(*rng);
      img.depth_m[static_cast<std::size_t>(v) * static_cast<std::size_t>(img.width) +
                  static_cast<std::size_t>(u)] = static_cast<float>(t);
    }
  }
  return img;
}

RgbdImage RenderRgbd(const World& world, const DepthCameraPose& pose, const DepthCameraModel& cam,
                     double brightness, std::mt19937_64* rng, double pixel_noise) {
  std::normal_distribution<double> noise(0.0, pixel_noise > 0.0 ? pixel_noise : 1.0);
  const auto dn = [&](double v) {
    double x = 255.0 * brightness * v;
    if (rng != nullptr && pixel_noise > 0.0) x += noise(*rng);
    return static_cast<std::uint8_t>(std::clamp(x, 0.0, 255.0));
  };
  RgbdImage img;
  img.width = std::max(0, cam.width);
  img.height = std::max(0, cam.height);
  const std::size_t n = static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height);
  img.rgb.assign(3 * n, 0);
  img.depth_m.assign(n, 0.0f);
  img.label.assign(n, kCamVidSky);
  if (n == 0 || !(cam.fx_px > 0) || !(cam.fy_px > 0)) return img;
  constexpr double kFarM = 30.0;
  const Scene sc = Gather(world, pose, kFarM);
  const CameraRays rays(pose, cam);
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      const V3 d = rays.At(u, v);
      const V3& o = rays.o;
      const double b = (v - cam.cy_px) / cam.fy_px;
      const Hit h = Cast(o, d, sc.prisms, sc.circles);
      Rgb c{0.55, 0.70, 0.92};  // sky, lighter towards the horizon
      std::uint8_t label = kCamVidSky;
      if (h.what == -2 || h.t > kFarM) {
        const double up = std::clamp(-b, 0.0, 1.0);
        c = {0.55 + 0.2 * (1 - up), 0.70 + 0.15 * (1 - up), 0.92};
      } else {
        const double x = o.x + h.t * d.x, y = o.y + h.t * d.y, z = o.z + h.t * d.z;
        if (h.what == -1) {
          const double t = Texture(x, y);
          const bool drivable = world.IsDrivable(x, y);
          c = drivable ? Rgb{0.30 + 0.35 * t, 0.30 + 0.35 * t, 0.32 + 0.35 * t}
                       : Rgb{0.10 + 0.3 * t, 0.30 + 0.45 * t, 0.08 + 0.22 * t};
          label = drivable ? kCamVidRoad : kCamVidTree;
        } else {
          const bool solid = h.what < static_cast<int>(sc.prisms.size());
          const HitKind k =
              solid ? sc.prism_kinds[static_cast<std::size_t>(h.what)]
                    : sc.circle_kinds[static_cast<std::size_t>(h.what) - sc.prisms.size()];
          // A solid texture: any face of any orientation cuts a non-repeating pattern.
          const double t = WallTexture(x, y, z);
          switch (k) {
            case HitKind::kBuilding:
              c = {0.55 + 0.3 * t, 0.45 + 0.25 * t, 0.38 + 0.2 * t};
              label = kCamVidBuilding;
              break;
            case HitKind::kParkedCar:
              c = {0.15 + 0.5 * t, 0.20 + 0.3 * t, 0.55 + 0.3 * t};
              label = kCamVidCar;
              break;
            case HitKind::kKerb:
              c = {0.70 + 0.2 * t, 0.70 + 0.2 * t, 0.68 + 0.2 * t};
              label = kCamVidPavement;
              break;
            case HitKind::kBin:
              c = {0.10 + 0.2 * t, 0.35 + 0.3 * t, 0.15 + 0.2 * t};
              label = kCamVidPole;
              break;
            default:
              c = {0.60 + 0.3 * t, 0.30 + 0.2 * t, 0.25 + 0.2 * t};  // people
              label = kCamVidPedestrian;
              break;
          }
        }
        img.depth_m[static_cast<std::size_t>(v) * static_cast<std::size_t>(img.width) +
                    static_cast<std::size_t>(u)] = static_cast<float>(h.t);
      }
      const std::size_t i = 3 * (static_cast<std::size_t>(v) * static_cast<std::size_t>(img.width) +
                                 static_cast<std::size_t>(u));
      img.label[i / 3] = label;
      img.rgb[i] = dn(c.r);
      img.rgb[i + 1] = dn(c.g);
      img.rgb[i + 2] = dn(c.b);
    }
  }
  return img;
}

}  // namespace autopilot::sim
