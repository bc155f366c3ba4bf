// WallClearance: wall segments in a boost::geometry R-tree; the nearest one to each route point
// gives the direction away from the wall; inside-ness by the even-odd rule on that segment's ring.

#include "autopilot/mapping/route_clearance.hpp"

#include <algorithm>
#include <boost/geometry.hpp>
#include <boost/geometry/index/rtree.hpp>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

namespace autopilot::mapping {
namespace {

namespace bg = boost::geometry;
namespace bgi = boost::geometry::index;
using Pt = bg::model::point<double, 2, bg::cs::cartesian>;
using Box = bg::model::box<Pt>;
using Vec2 = Eigen::Vector2d;
struct Wall {
  Vec2 a, b;
  std::int32_t ring = 0;
};
using WallValue = std::pair<Box, std::int32_t>;  // bounding box, index into walls
using WallTree = bgi::rtree<WallValue, bgi::rstar<16>>;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSearchStepM = 0.05;  // the sideways moves tried

Vec2 NearestOnSegment(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0.0) return a;
  const double t = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return a + t * ab;
}

bool InsideRing(const std::vector<Vec2>& ring, const Vec2& p) {
  bool inside = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
    const Vec2& a = ring[i];
    const Vec2& b = ring[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

bool In(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

}  // namespace

struct WallClearance::Impl {
  Options options;
  std::vector<std::vector<Vec2>> rings;
  std::vector<Wall> walls;
  WallTree tree;

  // The nearest wall point within `radius` of p (nullopt-free: distance +inf when none), and
  // whether p is inside any building whose wall is within that radius.
  struct Near {
    double distance = kInf;
    Vec2 point = Vec2::Zero();
    bool inside = false;
  };
  Near Nearest(const Vec2& p, double radius) const {
    Near n;
    const Box query(Pt(p.x() - radius, p.y() - radius), Pt(p.x() + radius, p.y() + radius));
    std::vector<std::int32_t> seen_rings;
    for (auto it = tree.qbegin(bgi::intersects(query)); it != tree.qend(); ++it) {
      const Wall& w = walls[static_cast<std::size_t>(it->second)];
      const Vec2 q = NearestOnSegment(p, w.a, w.b);
      const double d = (q - p).norm();
      if (d < n.distance) {
        n.distance = d;
        n.point = q;
      }
      if (std::find(seen_rings.begin(), seen_rings.end(), w.ring) == seen_rings.end()) {
        seen_rings.push_back(w.ring);
        if (InsideRing(rings[static_cast<std::size_t>(w.ring)], p)) n.inside = true;
      }
    }
    return n;
  }
};

core::Status WallClearance::Options::Validate() const {
  if (!In(clearance_m, 1e-6, 5.0)) return core::InvalidArgumentError("clearance_m not in (0, 5]");
  if (!In(max_shift_m, 1e-6, 10.0)) return core::InvalidArgumentError("max_shift_m not in (0, 10]");
  if (!In(step_m, 0.05, 5.0)) return core::InvalidArgumentError("step_m not in [0.05, 5]");
  if (!In(fade_m, 0.0, 100.0)) return core::InvalidArgumentError("fade_m not in [0, 100]");
  return core::Status::Ok();
}

WallClearance::WallClearance(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
WallClearance::WallClearance(WallClearance&&) noexcept = default;
WallClearance& WallClearance::operator=(WallClearance&&) noexcept = default;
WallClearance::~WallClearance() = default;

core::StatusOr<WallClearance> WallClearance::Create(const std::vector<std::vector<Vec2>>& rings,
                                                    const Options& options) {
  if (const core::Status s = options.Validate(); !s.ok()) {
    return core::InvalidArgumentError("WallClearance: " + s.message());
  }
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  std::vector<WallValue> values;
  for (const auto& ring : rings) {
    if (ring.size() < 3) continue;
    bool finite = true;
    for (const Vec2& v : ring) finite = finite && v.allFinite();
    if (!finite) continue;
    const auto r = static_cast<std::int32_t>(impl->rings.size());
    impl->rings.push_back(ring);
    for (std::size_t i = 0; i < ring.size(); ++i) {
      const Vec2& a = ring[i];
      const Vec2& b = ring[(i + 1) % ring.size()];
      values.emplace_back(Box(Pt(std::min(a.x(), b.x()), std::min(a.y(), b.y())),
                              Pt(std::max(a.x(), b.x()), std::max(a.y(), b.y()))),
                          static_cast<std::int32_t>(impl->walls.size()));
      impl->walls.push_back({a, b, r});
    }
  }
  impl->tree = WallTree(values.begin(), values.end());  // packed
  return WallClearance(std::move(impl));
}

double WallClearance::SignedDistance(const Vec2& p) const {
  if (impl_->walls.empty()) return kInf;
  // Widen the query until it finds a wall.
  for (double r = 2.0; r < 1e5; r *= 4.0) {
    const Impl::Near n = impl_->Nearest(p, r);
    if (std::isfinite(n.distance) && n.distance <= r) return n.inside ? -n.distance : n.distance;
  }
  return kInf;
}

std::vector<Vec2> WallClearance::Apply(const std::vector<Vec2>& route) const {
  const Options& o = impl_->options;
  // Densified: the original vertices, and points every step_m between them.
  std::vector<Vec2> pts;
  std::vector<double> s;
  double along = 0.0;
  for (std::size_t i = 0; i < route.size(); ++i) {
    if (i == 0 || !route[i].allFinite() || !route[i - 1].allFinite()) {
      if (i > 0 && route[i].allFinite() && route[i - 1].allFinite())
        along += (route[i] - route[i - 1]).norm();
      pts.push_back(route[i]);
      s.push_back(along);
      continue;
    }
    const Vec2 d = route[i] - route[i - 1];
    const double len = d.norm();
    const int n = std::max(1, static_cast<int>(std::ceil(len / o.step_m)));
    for (int k = 1; k <= n; ++k) {
      pts.push_back(route[i - 1] + d * (static_cast<double>(k) / n));
      s.push_back(along + len * k / n);
    }
    along += len;
  }
  if (pts.size() < 2 || impl_->walls.empty()) return pts;
  const double total = along;
  const double radius = o.clearance_m + o.max_shift_m;
  // The signed distance to the walls within reach (inside a building: negative).
  const auto Clear = [&](const Vec2& q) {
    const Impl::Near n = impl_->Nearest(q, radius);
    return n.inside ? -n.distance : n.distance;
  };
  std::vector<Vec2> shift(pts.size(), Vec2::Zero());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Vec2& p = pts[i];
    if (!p.allFinite() || s[i] < o.fade_m || s[i] > total - o.fade_m) continue;
    const double here = Clear(p);
    if (here >= o.clearance_m) continue;
    // Across the route (the way's own sideways direction), the least move that clears every
    // wall by clearance_m; where none does within max_shift_m (a passage narrower than twice
    // the clearance), the move that leaves the most room, if any leaves more than here.
    const Vec2 dir = pts[std::min(i + 1, pts.size() - 1)] - pts[i > 0 ? i - 1 : 0];
    if (!(dir.norm() > 1e-9)) continue;
    const Vec2 normal(-dir.y() / dir.norm(), dir.x() / dir.norm());
    double best_t = 0.0, best_room = here;
    for (double t = kSearchStepM; t <= o.max_shift_m + 1e-9; t += kSearchStepM) {
      for (const double sign : {1.0, -1.0}) {
        const double room = std::min(Clear(p + normal * (sign * t)), o.clearance_m);
        if (room > best_room + 1e-9) {
          best_room = room;
          best_t = sign * t;
        }
      }
      if (best_room >= o.clearance_m) break;
    }
    if (best_room < here + kSearchStepM) continue;  // nothing worth a move
    shift[i] = normal * best_t;
  }
  // Smoothed along the route (a 5-point mean: no zigzag where walls meet), faded at the ends.
  std::vector<Vec2> out(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    Vec2 sum = Vec2::Zero();
    int n = 0;
    for (std::size_t j = i >= 2 ? i - 2 : 0; j <= std::min(pts.size() - 1, i + 2); ++j) {
      sum += shift[j];
      ++n;
    }
    Vec2 mean = sum / n;
    // Never less than the point's own shift in its own direction: a smoothed shift short of it
    // would leave that point against the wall.
    if (shift[i].squaredNorm() > mean.squaredNorm()) mean = shift[i];
    out[i] = pts[i] + mean;
  }
  return out;
}

}  // namespace autopilot::mapping
