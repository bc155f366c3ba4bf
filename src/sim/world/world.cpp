#include "autopilot/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "world_static.hpp"

namespace autopilot::sim {
namespace {

bool Finite(std::initializer_list<double> values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

// Visits the grid cells the ray p + t d crosses for t in [0, t_max] in order (Amanatides & Woo
// 1987). visit(cell, t_enter, t_exit) returns true to stop.
template <class F>
void Traverse(const GridShape& g, Point2 p, Point2 d, double t_max, F&& visit) {
  double t0 = 0.0;
  double t1 = t_max;
  const double lo[2] = {g.origin_x_m, g.origin_y_m};
  const double hi[2] = {g.origin_x_m + g.nx * g.cell_m, g.origin_y_m + g.ny * g.cell_m};
  const double pp[2] = {p.x_m, p.y_m};
  const double dd[2] = {d.x_m, d.y_m};
  for (int k = 0; k < 2; ++k) {
    if (std::abs(dd[k]) < 1e-15) {
      if (pp[k] < lo[k] || pp[k] >= hi[k]) return;
      continue;
    }
    double ta = (lo[k] - pp[k]) / dd[k];
    double tb = (hi[k] - pp[k]) / dd[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t0 <= t1)) return;
  const double qx = p.x_m + d.x_m * t0;
  const double qy = p.y_m + d.y_m * t0;
  int ix = std::clamp(static_cast<int>(std::floor((qx - g.origin_x_m) / g.cell_m)), 0, g.nx - 1);
  int iy = std::clamp(static_cast<int>(std::floor((qy - g.origin_y_m) / g.cell_m)), 0, g.ny - 1);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const int step_x = d.x_m > 0.0 ? 1 : -1;
  const int step_y = d.y_m > 0.0 ? 1 : -1;
  double next_x = kInf;
  double next_y = kInf;
  double delta_x = kInf;
  double delta_y = kInf;
  if (std::abs(d.x_m) >= 1e-15) {
    next_x = (g.origin_x_m + (ix + (step_x > 0 ? 1 : 0)) * g.cell_m - p.x_m) / d.x_m;
    delta_x = g.cell_m / std::abs(d.x_m);
  }
  if (std::abs(d.y_m) >= 1e-15) {
    next_y = (g.origin_y_m + (iy + (step_y > 0 ? 1 : 0)) * g.cell_m - p.y_m) / d.y_m;
    delta_y = g.cell_m / std::abs(d.y_m);
  }
  double t_enter = t0;
  while (true) {
    const double t_exit = std::min({next_x, next_y, t1});
    if (visit(g.Index(ix, iy), t_enter, t_exit)) return;
    if (t_exit >= t1) return;
    t_enter = t_exit;
    if (next_x < next_y) {
      ix += step_x;
      next_x += delta_x;
      if (ix < 0 || ix >= g.nx) return;
    } else {
      iy += step_y;
      next_y += delta_y;
      if (iy < 0 || iy >= g.ny) return;
    }
  }
}

// Cell range of a box, clamped to the grid; false when the box misses the grid.
bool CellRange(const GridShape& g, const std::vector<Point2>& ring, int* x0, int* y0, int* x1,
               int* y1) {
  double lx = ring[0].x_m, ly = ring[0].y_m, hx = lx, hy = ly;
  for (const Point2& p : ring) {
    lx = std::min(lx, p.x_m);
    ly = std::min(ly, p.y_m);
    hx = std::max(hx, p.x_m);
    hy = std::max(hy, p.y_m);
  }
  const double fx0 = std::floor((lx - g.origin_x_m) / g.cell_m);
  const double fy0 = std::floor((ly - g.origin_y_m) / g.cell_m);
  const double fx1 = std::floor((hx - g.origin_x_m) / g.cell_m);
  const double fy1 = std::floor((hy - g.origin_y_m) / g.cell_m);
  if (!(fx1 >= 0.0 && fy1 >= 0.0 && fx0 < g.nx && fy0 < g.ny)) return false;
  *x0 = static_cast<int>(std::max(fx0, 0.0));
  *y0 = static_cast<int>(std::max(fy0, 0.0));
  *x1 = static_cast<int>(std::min(fx1, static_cast<double>(g.nx - 1)));
  *y1 = static_cast<int>(std::min(fy1, static_cast<double>(g.ny - 1)));
  return true;
}

bool InsideBuilding(const World::Static& s, Point2 p) {
  int ix, iy;
  if (!s.grid.CellOf(p.x_m, p.y_m, &ix, &iy)) return false;
  const int cell = s.grid.Index(ix, iy);
  for (const int* i = s.solid_cells.begin(cell); i != s.solid_cells.end(cell); ++i) {
    const Solid& solid = s.solids[static_cast<std::size_t>(*i)];
    if (solid.kind == HitKind::kBuilding && PointInPolygon(p, solid.ring)) return true;
  }
  return false;
}

}  // namespace

// --- static queries ---------------------------------------------------------------------------

bool StaticIsDrivable(const World::Static& s, Point2 p) {
  int ix, iy;
  if (!s.grid.CellOf(p.x_m, p.y_m, &ix, &iy)) return false;
  const int cell = s.grid.Index(ix, iy);
  for (const SegmentItem* it = s.drivable_cells.begin(cell); it != s.drivable_cells.end(cell);
       ++it) {
    if (PointSegmentDistanceSq(p, it->a, it->b) <= it->half_width_sq_m2) return true;
  }
  for (const int* i = s.drivable_area_cells.begin(cell); i != s.drivable_area_cells.end(cell);
       ++i) {
    if (PointInPolygon(p, s.drivable_areas[static_cast<std::size_t>(*i)])) return true;
  }
  return false;
}

int StaticSolidOverlapping(const World::Static& s, const std::vector<Point2>& ring) {
  int x0, y0, x1, y1;
  if (!CellRange(s.grid, ring, &x0, &y0, &x1, &y1)) return -1;
  int found = -1;
  for (int iy = y0; iy <= y1; ++iy) {
    for (int ix = x0; ix <= x1; ++ix) {
      const int cell = s.grid.Index(ix, iy);
      for (const int* i = s.solid_cells.begin(cell); i != s.solid_cells.end(cell); ++i) {
        if (found >= 0 && *i >= found) continue;  // the lowest index wins, whatever the cell order
        if (PolygonsOverlap(ring, s.solids[static_cast<std::size_t>(*i)].ring)) found = *i;
      }
    }
  }
  return found;
}

int StaticBinOverlapping(const World::Static& s, const std::vector<Point2>& ring) {
  int x0, y0, x1, y1;
  if (!CellRange(s.grid, ring, &x0, &y0, &x1, &y1)) return -1;
  int found = -1;
  for (int iy = y0; iy <= y1; ++iy) {
    for (int ix = x0; ix <= x1; ++ix) {
      const int cell = s.grid.Index(ix, iy);
      for (const CircleItem* c = s.bin_cells.begin(cell); c != s.bin_cells.end(cell); ++c) {
        if (found >= 0 && c->bin >= found) continue;
        if (PolygonCircleOverlap(ring, c->c, c->radius_m)) found = c->bin;
      }
    }
  }
  return found;
}

// --- World ------------------------------------------------------------------------------------

const char* HitKindName(HitKind kind) {
  switch (kind) {
    case HitKind::kNone:
      return "none";
    case HitKind::kBuilding:
      return "building";
    case HitKind::kParkedCar:
      return "parked_car";
    case HitKind::kKerb:
      return "kerb";
    case HitKind::kBin:
      return "bin";
    case HitKind::kPedestrian:
      return "pedestrian";
  }
  return "unknown";
}

core::Status World::Options::Validate() const {
  std::ostringstream bad;
  auto check = [&](bool ok, const char* what) {
    if (!ok) bad << (bad.tellp() > 0 ? "; " : "") << what;
  };
  check(Finite({origin.lat_deg, origin.lon_deg, origin.alt_m}) && std::abs(origin.lat_deg) <= 90 &&
            std::abs(origin.lon_deg) <= 180 && origin.alt_m >= -500 && origin.alt_m <= 9000,
        "origin out of range");
  for (const auto& [type, w] : way_width_m) {
    if (!(w >= 0.0 && w <= 30.0))
      bad << (bad.tellp() > 0 ? "; " : "") << "way_width_m." << type << " not in [0, 30]";
  }
  check(building_level_height_m > 0 && building_level_height_m <= 10,
        "building_level_height_m not in (0, 10]");
  check(building_default_height_m > 0 && building_default_height_m <= 300,
        "building_default_height_m not in (0, 300]");
  for (int n : {parked_cars, bins, kerbs, pedestrians}) {
    check(n >= 0 && n <= 10000, "an obstacle or pedestrian count not in [0, 10000]");
  }
  check(placed_boxes.size() <= 1000, "more than 1000 placed_boxes");
  for (const PlacedBox& b : placed_boxes) {
    check(Finite({b.x_m, b.y_m, b.yaw_rad}) && b.length_m > 0 && b.length_m <= 20 &&
              b.width_m > 0 && b.width_m <= 5 && b.height_m > 0 && b.height_m <= 10,
          "a placed box is not finite or out of range");
  }
  check(parked_car_length_m > 0 && parked_car_length_m <= 20, "parked_car_length_m");
  check(parked_car_width_m > 0 && parked_car_width_m <= 5, "parked_car_width_m");
  check(parked_car_height_m > 0 && parked_car_height_m <= 10, "parked_car_height_m");
  check(bin_radius_m > 0 && bin_radius_m <= 2, "bin_radius_m not in (0, 2]");
  check(bin_height_m > 0 && bin_height_m <= 5, "bin_height_m not in (0, 5]");
  check(kerb_length_m > 0 && kerb_length_m <= 50, "kerb_length_m not in (0, 50]");
  check(kerb_width_m > 0 && kerb_width_m <= 2, "kerb_width_m not in (0, 2]");
  check(kerb_height_m > 0 && kerb_height_m <= 1, "kerb_height_m not in (0, 1]");
  check(pedestrian_radius_m > 0 && pedestrian_radius_m <= 2, "pedestrian_radius_m not in (0, 2]");
  check(pedestrian_height_m > 0 && pedestrian_height_m <= 3, "pedestrian_height_m not in (0, 3]");
  check(pedestrian_min_speed_mps > 0 && pedestrian_min_speed_mps <= pedestrian_max_speed_mps &&
            pedestrian_max_speed_mps <= 5,
        "pedestrian speeds: need 0 < min <= max <= 5");
  check(pedestrian_cross_probability >= 0 && pedestrian_cross_probability <= 1,
        "pedestrian_cross_probability not in [0, 1]");
  check(pedestrian_max_pause_s >= 0 && pedestrian_max_pause_s <= 60,
        "pedestrian_max_pause_s not in [0, 60]");
  check(pedestrian_cross_min_width_m >= 0 && std::isfinite(pedestrian_cross_min_width_m),
        "pedestrian_cross_min_width_m < 0");
  check(pedestrian_patience_s >= 0 && pedestrian_patience_s <= 600,
        "pedestrian_patience_s not in [0, 600]");
  check(lidar_height_m >= 0 && lidar_height_m <= 10, "lidar_height_m not in [0, 10]");
  check(grid_cell_m >= 0.25 && grid_cell_m <= 50, "grid_cell_m not in [0.25, 50]");
  check(extent_m >= 0 && extent_m <= 20000, "extent_m not in [0, 20000]");
  check(sky_directions >= 4 && sky_directions <= 720, "sky_directions not in [4, 720]");
  check(sky_range_m > 0 && sky_range_m <= 2000, "sky_range_m not in (0, 2000]");
  check(antenna_height_m >= 0 && antenna_height_m <= 10, "antenna_height_m not in [0, 10]");
  check(max_file_bytes > 0, "max_file_bytes <= 0");
  if (bad.tellp() > 0) return core::InvalidArgumentError("World::Options: " + bad.str());
  return core::Status::Ok();
}

World::World(std::shared_ptr<const Static> s) : static_(std::move(s)) {
  walkers_ = SpawnWalkers(*static_);
  RefreshCircles();
}
World::World(World&&) noexcept = default;
World& World::operator=(World&&) noexcept = default;
World::World(const World&) = default;
World& World::operator=(const World&) = default;
World::~World() = default;

core::StatusOr<World> World::FromOsmFile(const std::string& path, const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return core::NotFoundError("cannot open OSM file " + path);
  const std::streamoff size = in.tellg();
  if (size < 0 || size > options.max_file_bytes) {
    return core::InvalidArgumentError(path + ": size " + std::to_string(size) +
                                      " bytes exceeds max_file_bytes");
  }
  std::string text(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  in.read(text.data(), size);
  if (!in) return core::InvalidArgumentError("cannot read OSM file " + path);
  auto world = FromOsmXml(text, options);
  if (!world.ok()) return core::InvalidArgumentError(path + ": " + world.status().message());
  return world;
}

core::StatusOr<World> World::FromOsmXml(std::string_view xml, const Options& options) {
  auto built = BuildStatic(xml, options);
  if (!built.ok()) return built.status();
  std::shared_ptr<Static> s = std::move(built).value();
  BuildIndex(s.get());  // buildings and roads: what obstacle placement checks against
  PlaceObstacles(s.get());
  BuildIndex(s.get());
  s->stats.pedestrians = s->walk_edges.empty() ? 0 : options.pedestrians;
  return World(std::shared_ptr<const Static>(std::move(s)));
}

Enu World::ToEnu(const Geo& geo) const {
  Enu e;
  static_->frame.Forward(geo.lat_deg, geo.lon_deg, geo.alt_m, e.x_m, e.y_m, e.z_m);
  return e;
}

Geo World::ToGeo(const Enu& enu) const {
  Geo g;
  static_->frame.Reverse(enu.x_m, enu.y_m, enu.z_m, g.lat_deg, g.lon_deg, g.alt_m);
  return g;
}

void World::Step(double dt_s) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return;
  for (Walker& w : walkers_) {
    if (!keep_out_) {
      w.waited_s = 0.0;
      AdvanceWalker(*static_, dt_s, &w);
      continue;
    }
    Walker next = w;
    AdvanceWalker(*static_, dt_s, &next);
    const Point2 c = keep_out_->centre;
    const double own = static_->options.pedestrian_radius_m;
    const bool around = pass_radius_m_ > 0.0 && w.phase == Walker::Phase::kDetour;
    const double r = (around ? pass_radius_m_ : keep_out_->radius_m) + own;
    const double d0 = Norm(Sub(w.Position(), c));
    const double d1 = Norm(Sub(next.Position(), c));
    if (d1 < r && d1 < d0) {  // waits for the robot
      w.waited_s += dt_s;
      if (pass_radius_m_ > 0.0 && w.waited_s >= static_->options.pedestrian_patience_s) {
        StartDetour(c, pass_radius_m_ + own, &w);
        w.waited_s = 0.0;
      }
      continue;
    }
    next.waited_s = 0.0;
    w = std::move(next);
  }
  for (Crossing& c : crossings_) c.elapsed_s += dt_s;
  time_s_ += dt_s;
  RefreshCircles();
}

void World::AddCrossing(Point2 from, Point2 to, double speed_mps) {
  if (!(speed_mps > 0) || !std::isfinite(from.x_m + from.y_m + to.x_m + to.y_m)) return;
  crossings_.push_back({from, to, Norm(Sub(to, from)) / speed_mps, 0.0});
  RefreshCircles();
}

void World::RefreshCircles() {
  pedestrian_circles_.resize(walkers_.size());
  for (std::size_t i = 0; i < walkers_.size(); ++i) {
    pedestrian_circles_[i] = {walkers_[i].Position(), static_->options.pedestrian_radius_m,
                              static_->options.pedestrian_height_m};
  }
  for (const Crossing& c : crossings_) {
    if (c.elapsed_s >= c.duration_s) continue;
    const double f = c.duration_s > 0 ? c.elapsed_s / c.duration_s : 1.0;
    pedestrian_circles_.push_back({Add(c.from, Scale(Sub(c.to, c.from), f)),
                                   static_->options.pedestrian_radius_m,
                                   static_->options.pedestrian_height_m});
  }
}

bool World::IsDrivable(double x_m, double y_m) const {
  return StaticIsDrivable(*static_, {x_m, y_m});
}

bool World::IsInsideSolid(double x_m, double y_m) const {
  const Static& s = *static_;
  int ix, iy;
  if (!s.grid.CellOf(x_m, y_m, &ix, &iy)) return false;
  const int cell = s.grid.Index(ix, iy);
  for (const int* i = s.solid_cells.begin(cell); i != s.solid_cells.end(cell); ++i) {
    if (PointInPolygon({x_m, y_m}, s.solids[static_cast<std::size_t>(*i)].ring)) return true;
  }
  return false;
}

RayHit World::RayCast(double x_m, double y_m, double angle_rad, double max_range_m) const {
  return RayCast(x_m, y_m, angle_rad, max_range_m, static_->options.lidar_height_m);
}

RayHit World::RayCast(double x_m, double y_m, double angle_rad, double max_range_m,
                      double scan_height_m) const {
  RayHit hit;
  if (!Finite({x_m, y_m, angle_rad, max_range_m, scan_height_m}) || !(max_range_m > 0.0)) {
    return hit;
  }
  const Point2 p{x_m, y_m};
  const Point2 d{std::cos(angle_rad), std::sin(angle_rad)};
  double best = max_range_m;
  for (std::size_t i = 0; i < pedestrian_circles_.size(); ++i) {
    const Circle& c = pedestrian_circles_[i];
    if (c.height_m <= scan_height_m) continue;
    const double t = RayCircle(p, d, c.centre, c.radius_m);
    if (t >= 0.0 && t < best) {
      best = t;
      hit = {true, t, HitKind::kPedestrian, static_cast<int>(i)};
    }
  }
  const Static& s = *static_;
  Traverse(s.grid, p, d, best, [&](int cell, double /*t_enter*/, double t_exit) {
    for (const EdgeItem* e = s.edge_cells.begin(cell); e != s.edge_cells.end(cell); ++e) {
      if (e->height_m <= scan_height_m) continue;
      const double t = RaySegment(p, d, e->a, e->b);
      if (t >= 0.0 && t < best) {
        best = t;
        hit = {true, t, s.solids[static_cast<std::size_t>(e->solid)].kind, e->solid};
      }
    }
    for (const CircleItem* c = s.bin_cells.begin(cell); c != s.bin_cells.end(cell); ++c) {
      if (c->height_m <= scan_height_m) continue;
      const double t = RayCircle(p, d, c->c, c->radius_m);
      if (t >= 0.0 && t < best) {
        best = t;
        hit = {true, t, HitKind::kBin, c->bin};
      }
    }
    return best <= t_exit;  // a hit inside this cell beats everything in later cells
  });
  return hit;
}

FootprintCheck World::FootprintCollides(double x_m, double y_m, double yaw_rad, double length_m,
                                        double width_m) const {
  FootprintCheck out;
  if (!Finite({x_m, y_m, yaw_rad, length_m, width_m}) || !(length_m > 0.0) || !(width_m > 0.0)) {
    return out;
  }
  const Point2 c{x_m, y_m};
  const std::vector<Point2> ring = Rectangle(c, yaw_rad, length_m, width_m);
  if (const int i = StaticSolidOverlapping(*static_, ring); i >= 0) {
    out = {true, static_->solids[static_cast<std::size_t>(i)].kind, i, false};
  } else if (const int b = StaticBinOverlapping(*static_, ring); b >= 0) {
    out = {true, HitKind::kBin, b, false};
  } else {
    for (std::size_t k = 0; k < pedestrian_circles_.size(); ++k) {
      const Circle& p = pedestrian_circles_[k];
      if (PolygonCircleOverlap(ring, p.centre, p.radius_m)) {
        out = {true, HitKind::kPedestrian, static_cast<int>(k), false};
        break;
      }
    }
  }
  for (std::size_t k = 0; k < ring.size() && !out.off_drivable; ++k) {
    const Point2 mid = Scale(Add(ring[k], ring[(k + 1) % ring.size()]), 0.5);
    out.off_drivable = !IsDrivable(ring[k].x_m, ring[k].y_m) || !IsDrivable(mid.x_m, mid.y_m);
  }
  out.off_drivable = out.off_drivable || !IsDrivable(x_m, y_m);
  return out;
}

double World::SkyVisibility(double x_m, double y_m) const {
  const Static& s = *static_;
  if (!Finite({x_m, y_m})) return 0.0;
  const Point2 p{x_m, y_m};
  if (InsideBuilding(s, p)) return 0.0;
  const double ant = s.options.antenna_height_m;
  const double tallest = s.max_building_height_m - ant;
  if (tallest <= 0.0) return 1.0;
  const int n = s.options.sky_directions;
  double sum = 0.0;
  for (int k = 0; k < n; ++k) {
    const double az = 2.0 * kPi * k / n;
    const Point2 d{std::cos(az), std::sin(az)};
    double best_tan = 0.0;  // tangent of the highest masking elevation so far
    Traverse(s.grid, p, d, s.options.sky_range_m, [&](int cell, double t_enter, double) {
      if (tallest <= best_tan * std::max(t_enter, 1e-3)) return true;  // nothing can rise above
      for (const EdgeItem* e = s.edge_cells.begin(cell); e != s.edge_cells.end(cell); ++e) {
        if (!e->building || e->height_m <= ant) continue;
        const double t = RaySegment(p, d, e->a, e->b);
        if (t > 1e-6) best_tan = std::max(best_tan, (e->height_m - ant) / t);
      }
      return false;
    });
    sum += 1.0 - best_tan / std::sqrt(1.0 + best_tan * best_tan);  // 1 - sin(elevation)
  }
  return sum / n;
}

std::optional<Place> World::FindPlace(std::string_view name) const {
  auto it = static_->place_by_lower_name.find(ToLower(name));
  if (it == static_->place_by_lower_name.end()) return std::nullopt;
  return static_->places[static_cast<std::size_t>(it->second)];
}

const std::vector<Place>& World::places() const { return static_->places; }
const std::vector<Solid>& World::solids() const { return static_->solids; }
const std::vector<Circle>& World::bins() const { return static_->bins; }
const std::vector<DrivableSegment>& World::drivable_segments() const { return static_->segments; }
const std::vector<std::string>& World::way_types() const { return static_->way_types; }
Point2 World::bounds_min() const { return {static_->grid.origin_x_m, static_->grid.origin_y_m}; }
Point2 World::bounds_max() const {
  const GridShape& g = static_->grid;
  return {g.origin_x_m + g.nx * g.cell_m, g.origin_y_m + g.ny * g.cell_m};
}
const WorldStats& World::stats() const { return static_->stats; }
const World::Options& World::options() const { return static_->options; }

World::Options WorldOptionsFromSite(const SiteConfig& site, std::uint64_t seed) {
  World::Options o;
  o.origin = site.origin;
  o.way_width_m = site.way_width_m;
  o.building_level_height_m = site.building_level_height_m;
  o.building_default_height_m = site.building_default_height_m;
  o.seed = seed;
  o.parked_cars = site.parked_cars;
  o.bins = site.bins;
  o.kerbs = site.kerbs;
  o.pedestrians = site.pedestrians;
  o.extent_m = site.sim_extent_m;
  return o;
}

}  // namespace autopilot::sim
