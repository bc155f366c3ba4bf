// WallClearance: wall segments and building outlines in boost::geometry R-trees. A point's room
// is its distance to the nearest wall within reach (negative inside a building, boost's
// `within` on the outline), capped at the reach: a move only needs to know whether it clears.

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
using Polygon = bg::model::polygon<Pt>;
using Vec2 = Eigen::Vector2d;
struct Wall {
  Vec2 a, b;
};
using Indexed = std::pair<Box, std::int32_t>;  // a bounding box, an index into walls or outlines
using Tree = bgi::rtree<Indexed, bgi::rstar<16>>;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSearchStepM = 0.05;  // the sideways moves tried

double SegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

Box Around(const Vec2& p, double r) {
  return Box(Pt(p.x() - r, p.y() - r), Pt(p.x() + r, p.y() + r));
}

bool In(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

// The route's points every step_m (its vertices kept) and each one's arc length.
std::vector<Vec2> Densify(const std::vector<Vec2>& route, double step_m, std::vector<double>* s) {
  std::vector<Vec2> pts;
  double along = 0.0;
  for (std::size_t i = 0; i < route.size(); ++i) {
    const Vec2 d = i > 0 ? Vec2(route[i] - route[i - 1]) : Vec2::Zero();
    const double len = d.norm();
    if (i == 0 || !std::isfinite(len)) {  // the first point, or one next to a non-finite one
      pts.push_back(route[i]);
      s->push_back(along);
      continue;
    }
    const int n = std::max(1, static_cast<int>(std::ceil(len / step_m)));
    for (int k = 1; k <= n; ++k) {
      pts.push_back(route[i - 1] + d * (static_cast<double>(k) / n));
      s->push_back(along + len * k / n);
    }
    along += len;
  }
  return pts;
}

}  // namespace

struct WallClearance::Impl {
  Options options;
  std::vector<Wall> walls;
  Tree wall_tree;
  std::vector<Polygon> outlines;
  Tree outline_tree;

  // The distance from p to the nearest wall, at most `reach`; negative (at most -reach) inside
  // a building.
  double Room(const Vec2& p, double reach) const {
    double d = reach;
    for (auto it = wall_tree.qbegin(bgi::intersects(Around(p, reach))); it != wall_tree.qend();
         ++it) {
      const Wall& w = walls[static_cast<std::size_t>(it->second)];
      d = std::min(d, SegmentDistance(p, w.a, w.b));
    }
    const Pt q(p.x(), p.y());
    for (auto it = outline_tree.qbegin(bgi::contains(q)); it != outline_tree.qend(); ++it) {
      if (bg::within(q, outlines[static_cast<std::size_t>(it->second)])) return -d;
    }
    return d;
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
  std::vector<Indexed> walls, outlines;
  for (const auto& ring : rings) {
    if (ring.size() < 3 ||
        !std::all_of(ring.begin(), ring.end(), [](const Vec2& v) { return v.allFinite(); })) {
      continue;
    }
    Polygon poly;
    for (const Vec2& v : ring) bg::append(poly.outer(), Pt(v.x(), v.y()));
    bg::correct(poly);  // closed, in boost's orientation, whichever way the map drew it
    outlines.emplace_back(bg::return_envelope<Box>(poly),
                          static_cast<std::int32_t>(impl->outlines.size()));
    impl->outlines.push_back(std::move(poly));
    for (std::size_t i = 0; i < ring.size(); ++i) {
      const Vec2& a = ring[i];
      const Vec2& b = ring[(i + 1) % ring.size()];
      walls.emplace_back(Box(Pt(std::min(a.x(), b.x()), std::min(a.y(), b.y())),
                             Pt(std::max(a.x(), b.x()), std::max(a.y(), b.y()))),
                         static_cast<std::int32_t>(impl->walls.size()));
      impl->walls.push_back({a, b});
    }
  }
  impl->wall_tree = Tree(walls.begin(), walls.end());  // packed
  impl->outline_tree = Tree(outlines.begin(), outlines.end());
  return WallClearance(std::move(impl));
}

double WallClearance::SignedDistance(const Vec2& p) const {
  if (impl_->walls.empty()) return kInf;
  // Widen the reach until a wall is nearer than it.
  for (double r = 2.0; r < 1e6; r *= 4.0) {
    const double d = impl_->Room(p, r);
    if (std::abs(d) < r) return d;
  }
  return kInf;
}

std::vector<Vec2> WallClearance::Apply(const std::vector<Vec2>& route) const {
  const Options& o = impl_->options;
  std::vector<double> s;
  const std::vector<Vec2> pts = Densify(route, o.step_m, &s);
  if (pts.size() < 2 || impl_->walls.empty()) return pts;
  const double total = s.back();
  // A move only has to know whether it clears the walls by clearance_m.
  const auto Clear = [&](const Vec2& q) { return impl_->Room(q, o.clearance_m); };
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
  // Smoothed along the route (a 5-point mean: no zigzag where walls meet).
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
