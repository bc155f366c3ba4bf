// Seeded static obstacles: parked cars on service-road sides and in parking areas, kerb stones
// just off road edges, bins at way edges. Placement retries a bounded number of times and
// places fewer than asked when the map has no room.

#include <algorithm>
#include <cmath>

#include "world_static.hpp"

namespace autopilot::sim {
namespace {

constexpr int kAttemptsPerObstacle = 50;
constexpr double kJunctionClearanceM = 5.0;  // keep obstacles off segment ends (junctions, bends)

struct Candidates {
  std::vector<int> segments;
  std::vector<double> cumulative_m;
  void Add(int seg, double len) {
    segments.push_back(seg);
    cumulative_m.push_back((cumulative_m.empty() ? 0.0 : cumulative_m.back()) + len);
  }
  int Pick(Rng* rng) const {
    if (segments.empty()) return -1;
    const double r = rng->Uniform() * cumulative_m.back();
    const auto it = std::upper_bound(cumulative_m.begin(), cumulative_m.end(), r);
    const auto i =
        std::min(static_cast<std::size_t>(it - cumulative_m.begin()), segments.size() - 1);
    return segments[i];
  }
};

double SegmentPolygonDistanceSq(Point2 a, Point2 b, const std::vector<Point2>& ring) {
  double best = std::min(PointSegmentDistanceSq(a, ring[0], ring[0]),
                         PointSegmentDistanceSq(b, ring[0], ring[0]));
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const Point2 c = ring[i];
    const Point2 d = ring[(i + 1) % ring.size()];
    if (SegmentsIntersect(a, b, c, d)) return 0.0;
    best = std::min({best, PointSegmentDistanceSq(a, c, d), PointSegmentDistanceSq(b, c, d),
                     PointSegmentDistanceSq(c, a, b)});
  }
  if (PointInPolygon(a, ring)) return 0.0;
  return best;
}

// Smallest distance from the polygon to a drivable centreline near it, minus that way's half
// width when `surface` (negative: the polygon overlaps the surface).
double ClearanceToWays(const World::Static& s, const std::vector<Point2>& ring, bool surface) {
  Point2 lo = ring[0];
  Point2 hi = ring[0];
  for (const Point2& p : ring) {
    lo = {std::min(lo.x_m, p.x_m), std::min(lo.y_m, p.y_m)};
    hi = {std::max(hi.x_m, p.x_m), std::max(hi.y_m, p.y_m)};
  }
  double best = 1e9;
  const GridShape& g = s.grid;
  int x0, y0, x1, y1;
  if (!g.CellOf(lo.x_m, lo.y_m, &x0, &y0) || !g.CellOf(hi.x_m, hi.y_m, &x1, &y1)) return -1.0;
  for (int iy = y0; iy <= y1; ++iy) {
    for (int ix = x0; ix <= x1; ++ix) {
      const int cell = g.Index(ix, iy);
      for (const SegmentItem* it = s.drivable_cells.begin(cell); it != s.drivable_cells.end(cell);
           ++it) {
        const double d = std::sqrt(SegmentPolygonDistanceSq(it->a, it->b, ring)) -
                         (surface ? std::sqrt(it->half_width_sq_m2) : 0.0);
        best = std::min(best, d);
      }
    }
  }
  return best;
}

struct Placer {
  World::Static* s;
  Rng rng;
  std::vector<std::vector<Point2>> placed;  // cars and kerbs so far
  std::vector<Point2> placed_centres;
  std::vector<double> placed_radii;

  bool FreeOfPlaced(const std::vector<Point2>& ring, Point2 centre, double radius) const {
    for (std::size_t i = 0; i < placed.size(); ++i) {
      if (Norm(Sub(centre, placed_centres[i])) > radius + placed_radii[i]) continue;
      if (PolygonsOverlap(ring, placed[i])) return false;
    }
    return true;
  }
  bool Accept(const std::vector<Point2>& ring, Point2 centre, double radius, HitKind kind,
              double height_m = -1.0) {
    if (StaticSolidOverlapping(*s, ring) >= 0 || !FreeOfPlaced(ring, centre, radius)) {
      return false;
    }
    placed.push_back(ring);
    placed_centres.push_back(centre);
    placed_radii.push_back(radius);
    Solid solid;
    solid.kind = kind;
    solid.ring = ring;
    const double default_height_m =
        kind == HitKind::kParkedCar ? s->options.parked_car_height_m : s->options.kerb_height_m;
    solid.height_m = height_m > 0 ? height_m : default_height_m;
    s->solids.push_back(std::move(solid));
    return true;
  }
};

}  // namespace

void PlaceObstacles(World::Static* s) {
  const World::Options& o = s->options;
  Placer placer{s, Rng(o.seed ^ 0x6F6273746163ULL), {}, {}, {}};
  Rng& rng = placer.rng;

  Candidates service;
  Candidates roads;
  Candidates any;
  for (std::size_t i = 0; i < s->segments.size(); ++i) {
    const DrivableSegment& seg = s->segments[i];
    const double len = Norm(Sub(seg.b, seg.a));
    const std::string& type = s->way_types[static_cast<std::size_t>(seg.way_index)];
    if (type == "service") service.Add(static_cast<int>(i), len);
    if (type == "service" || type == "residential") roads.Add(static_cast<int>(i), len);
    any.Add(static_cast<int>(i), len);
  }
  auto along = [&](int seg_index, double* len, Point2* dir, Point2* normal) {
    const DrivableSegment& seg = s->segments[static_cast<std::size_t>(seg_index)];
    *len = Norm(Sub(seg.b, seg.a));
    *dir = Scale(Sub(seg.b, seg.a), 1.0 / *len);
    *normal = {-dir->y_m, dir->x_m};
  };

  // The caller's boxes first; the seeded obstacles keep clear of them.
  for (const PlacedBox& b : o.placed_boxes) {
    const Point2 c{b.x_m, b.y_m};
    const auto ring = Rectangle(c, b.yaw_rad, b.length_m, b.width_m);
    if (placer.Accept(ring, c, 0.5 * std::hypot(b.length_m, b.width_m), HitKind::kParkedCar,
                      b.height_m)) {
      ++s->stats.placed_boxes;
    }
  }

  // Parked cars: half in parking areas when the map has some, the rest along service roads.
  const double car_radius = 0.5 * std::hypot(o.parked_car_length_m, o.parked_car_width_m);
  const int in_areas = s->drivable_areas.empty() ? 0 : o.parked_cars / 2;
  int cars = 0;
  for (int attempt = 0; cars < in_areas && attempt < kAttemptsPerObstacle * in_areas; ++attempt) {
    const auto& area =
        s->drivable_areas[static_cast<std::size_t>(rng.Next() % s->drivable_areas.size())];
    Point2 lo = area[0];
    Point2 hi = area[0];
    double longest = 0.0;
    double yaw = 0.0;
    for (std::size_t i = 0; i < area.size(); ++i) {
      const Point2 e = Sub(area[(i + 1) % area.size()], area[i]);
      if (Norm(e) > longest) {
        longest = Norm(e);
        yaw = std::atan2(e.y_m, e.x_m);
      }
      lo = {std::min(lo.x_m, area[i].x_m), std::min(lo.y_m, area[i].y_m)};
      hi = {std::max(hi.x_m, area[i].x_m), std::max(hi.y_m, area[i].y_m)};
    }
    const Point2 c{rng.Uniform(lo.x_m, hi.x_m), rng.Uniform(lo.y_m, hi.y_m)};
    // Cars park across the long side, nose in or out.
    yaw += 0.5 * kPi + (rng.Bernoulli(0.5) ? kPi : 0.0);
    const auto ring = Rectangle(c, yaw, o.parked_car_length_m, o.parked_car_width_m);
    if (!std::all_of(ring.begin(), ring.end(), [&](Point2 p) { return PointInPolygon(p, area); })) {
      continue;
    }
    if (ClearanceToWays(*s, ring, /*surface=*/true) < 0.3) continue;  // keep aisles free
    if (placer.Accept(ring, c, car_radius, HitKind::kParkedCar)) ++cars;
  }
  const int on_roads = o.parked_cars - cars;
  int road_cars = 0;
  for (int attempt = 0; road_cars < on_roads && attempt < kAttemptsPerObstacle * on_roads;
       ++attempt) {
    const int seg = service.Pick(&rng);
    if (seg < 0) break;
    double len;
    Point2 dir;
    Point2 normal;
    along(seg, &len, &dir, &normal);
    const double margin = kJunctionClearanceM + 0.5 * o.parked_car_length_m;
    if (len < 2.0 * margin) continue;
    const DrivableSegment& sg = s->segments[static_cast<std::size_t>(seg)];
    const double t = rng.Uniform(margin, len - margin);
    const double side = rng.Bernoulli(0.5) ? 1.0 : -1.0;
    // Two wheels on the verge: the outer side 0.3 m beyond the road edge.
    const double offset = std::max(sg.half_width_m + 0.3 - 0.5 * o.parked_car_width_m,
                                   0.5 * o.parked_car_width_m + 0.2);
    const Point2 c = Add(Add(sg.a, Scale(dir, t)), Scale(normal, side * offset));
    const auto ring =
        Rectangle(c, std::atan2(dir.y_m, dir.x_m), o.parked_car_length_m, o.parked_car_width_m);
    if (ClearanceToWays(*s, ring, /*surface=*/false) <= 0.0) continue;  // no centreline blocked
    if (placer.Accept(ring, c, car_radius, HitKind::kParkedCar)) ++road_cars;
  }
  s->stats.parked_cars = cars + road_cars;

  const double kerb_radius = 0.5 * std::hypot(o.kerb_length_m, o.kerb_width_m);
  int kerbs = 0;
  for (int attempt = 0; kerbs < o.kerbs && attempt < kAttemptsPerObstacle * o.kerbs; ++attempt) {
    const int seg = roads.Pick(&rng);
    if (seg < 0) break;
    double len;
    Point2 dir;
    Point2 normal;
    along(seg, &len, &dir, &normal);
    const double margin = 2.0 + 0.5 * o.kerb_length_m;
    if (len < 2.0 * margin) continue;
    const DrivableSegment& sg = s->segments[static_cast<std::size_t>(seg)];
    const double t = rng.Uniform(margin, len - margin);
    const double side = rng.Bernoulli(0.5) ? 1.0 : -1.0;
    const double offset = sg.half_width_m + 0.05 + 0.5 * o.kerb_width_m;
    const Point2 c = Add(Add(sg.a, Scale(dir, t)), Scale(normal, side * offset));
    const auto ring = Rectangle(c, std::atan2(dir.y_m, dir.x_m), o.kerb_length_m, o.kerb_width_m);
    if (std::any_of(ring.begin(), ring.end(), [&](Point2 p) { return StaticIsDrivable(*s, p); })) {
      continue;  // a kerb borders the surface, it never lies on it
    }
    if (placer.Accept(ring, c, kerb_radius, HitKind::kKerb)) ++kerbs;
  }
  s->stats.kerbs = kerbs;

  for (int attempt = 0;
       static_cast<int>(s->bins.size()) < o.bins && attempt < kAttemptsPerObstacle * o.bins;
       ++attempt) {
    const int seg = any.Pick(&rng);
    if (seg < 0) break;
    double len;
    Point2 dir;
    Point2 normal;
    along(seg, &len, &dir, &normal);
    if (len < 2.0) continue;
    const DrivableSegment& sg = s->segments[static_cast<std::size_t>(seg)];
    const double t = rng.Uniform(1.0, len - 1.0);
    const double side = rng.Bernoulli(0.5) ? 1.0 : -1.0;
    const double offset = sg.half_width_m + rng.Uniform(-0.4, 0.4);
    const Point2 c = Add(Add(sg.a, Scale(dir, t)), Scale(normal, side * offset));
    const double r = o.bin_radius_m;
    const auto box = Rectangle(c, 0.0, 2.0 * r, 2.0 * r);
    if (ClearanceToWays(*s, box, /*surface=*/false) < 0.4) continue;  // room to pass
    if (StaticSolidOverlapping(*s, box) >= 0 || !placer.FreeOfPlaced(box, c, r * std::sqrt(2.0))) {
      continue;
    }
    bool near_bin = false;
    for (const Circle& b : s->bins) near_bin = near_bin || Norm(Sub(b.centre, c)) < 2.0 * r + 0.5;
    if (near_bin) continue;
    s->bins.push_back({c, r, o.bin_height_m});
  }
  s->stats.bins = static_cast<int>(s->bins.size());
}

}  // namespace autopilot::sim
