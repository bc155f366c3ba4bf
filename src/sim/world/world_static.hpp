#pragma once
// Private to sim_world: the immutable part of a World (geometry, its grid index, the pedestrian
// graph) and the small 2D geometry and random helpers the .cpp files share.

#include <GeographicLib/LocalCartesian.hpp>
#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "autopilot/sim/world.hpp"

namespace autopilot::sim {

// --- random: SplitMix64 (Steele, Lea, Flood 2014), identical on every standard library -------
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  bool Bernoulli(double p) { return Uniform() < p; }
  std::uint64_t state() const { return state_; }

 private:
  std::uint64_t state_;
};

constexpr double kPi = 3.14159265358979323846;

// --- 2D geometry --------------------------------------------------------------------------
inline Point2 Sub(Point2 a, Point2 b) { return {a.x_m - b.x_m, a.y_m - b.y_m}; }
inline Point2 Add(Point2 a, Point2 b) { return {a.x_m + b.x_m, a.y_m + b.y_m}; }
inline Point2 Scale(Point2 a, double s) { return {a.x_m * s, a.y_m * s}; }
inline double Dot(Point2 a, Point2 b) { return a.x_m * b.x_m + a.y_m * b.y_m; }
inline double Cross(Point2 a, Point2 b) { return a.x_m * b.y_m - a.y_m * b.x_m; }
inline double Norm(Point2 a) { return std::hypot(a.x_m, a.y_m); }

double PointSegmentDistanceSq(Point2 p, Point2 a, Point2 b);
bool SegmentsIntersect(Point2 a, Point2 b, Point2 c, Point2 d);
bool PointInPolygon(Point2 p, const std::vector<Point2>& ring);
// Polygons given as rings; true when they overlap (edge crossing or one inside the other).
bool PolygonsOverlap(const std::vector<Point2>& a, const std::vector<Point2>& b);
bool PolygonCircleOverlap(const std::vector<Point2>& ring, Point2 c, double r);
// Distance along the ray p + t d (|d| = 1) to segment ab, or a negative value when it misses.
double RaySegment(Point2 p, Point2 d, Point2 a, Point2 b);
// Nearest t >= 0 where the ray enters (or, from inside, leaves) the circle; negative: misses.
double RayCircle(Point2 p, Point2 d, Point2 c, double r);
// Rectangle centred at c, length along yaw, counter-clockwise corners.
std::vector<Point2> Rectangle(Point2 c, double yaw_rad, double length_m, double width_m);
double SignedArea(const std::vector<Point2>& ring);

// --- uniform grid with per-cell item lists (compressed rows) -------------------------------
struct GridShape {
  double origin_x_m = 0.0;
  double origin_y_m = 0.0;
  double cell_m = 1.0;
  int nx = 0;
  int ny = 0;
  bool CellOf(double x_m, double y_m, int* ix, int* iy) const;
  int Index(int ix, int iy) const { return iy * nx + ix; }
  std::size_t Cells() const { return static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny); }
};

template <class T>
class CellLists {
 public:
  // Items come as (cell, item) pairs; any order.
  void Build(const GridShape& shape, std::vector<std::pair<int, T>> pairs) {
    start_.assign(shape.Cells() + 1, 0);
    for (const auto& [cell, item] : pairs) ++start_[static_cast<std::size_t>(cell) + 1];
    for (std::size_t i = 1; i < start_.size(); ++i) start_[i] += start_[i - 1];
    items_.resize(pairs.size());
    std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
    for (auto& [cell, item] : pairs) items_[fill[static_cast<std::size_t>(cell)]++] = item;
  }
  const T* begin(int cell) const { return items_.data() + start_[static_cast<std::size_t>(cell)]; }
  const T* end(int cell) const {
    return items_.data() + start_[static_cast<std::size_t>(cell) + 1];
  }

 private:
  std::vector<std::uint32_t> start_;
  std::vector<T> items_;
};

struct EdgeItem {
  Point2 a;
  Point2 b;
  double height_m = 0.0;
  int solid = -1;
  bool building = false;
};

struct CircleItem {
  Point2 c;
  double radius_m = 0.0;
  double height_m = 0.0;
  int bin = -1;
};

struct SegmentItem {
  Point2 a;
  Point2 b;
  double half_width_sq_m2 = 0.0;
};

// The graph pedestrians walk: OSM nodes of the drivable ways and the segments between them.
struct WalkEdge {
  int v0 = -1;
  int v1 = -1;
  double half_width_m = 0.0;
  double length_m = 0.0;
};
struct WalkVertex {
  Point2 p;
  std::vector<int> edges;
};

struct World::Static {
  World::Options options;
  GeographicLib::LocalCartesian frame;
  WorldStats stats;

  std::vector<DrivableSegment> segments;
  std::vector<std::string> way_types;
  std::vector<std::vector<Point2>> drivable_areas;
  std::vector<Solid> solids;
  std::vector<Circle> bins;
  std::vector<Place> places;
  std::unordered_map<std::string, int> place_by_lower_name;
  double max_building_height_m = 0.0;

  GridShape grid;
  CellLists<SegmentItem> drivable_cells;
  CellLists<int> drivable_area_cells;
  CellLists<EdgeItem> edge_cells;
  CellLists<int> solid_cells;
  CellLists<CircleItem> bin_cells;

  std::vector<WalkVertex> walk_vertices;
  std::vector<WalkEdge> walk_edges;
  std::vector<double> walk_edge_cumulative_m;  // for length-weighted spawning
};

// One pedestrian: a sequence of straight legs, each drawn when the previous one ends.
struct World::Walker {
  enum class Phase : std::uint8_t { kWalk, kCross, kPause, kDetour };
  Rng rng{0};
  double speed_mps = 1.0;
  double lateral_fraction = 0.5;  // of the way's half width, from the centreline
  int side = 1;                   // +1 left of the travel direction, -1 right
  int edge = -1;                  // edge being walked
  int from_vertex = -1;
  int to_vertex = -1;
  Phase phase = Phase::kWalk;
  Point2 leg_start;
  Point2 leg_end;
  double leg_duration_s = 1.0;
  double leg_elapsed_s = 0.0;
  double waited_s = 0.0;  // kept waiting by the keep-out since the last step
  // Walking around the keep-out (kDetour): legs to the waypoint beside it, to detour_to past
  // it, then to resume_to, where the leg it interrupted (in resume_phase) was going;
  // detour_left counts the legs after the current one.
  int detour_left = 0;
  Point2 detour_to;
  Point2 resume_to;
  Phase resume_phase = Phase::kWalk;
  Point2 Position() const;
};

std::string ToLower(std::string_view s);

// Builds the geometry and index from the OSM text (world_build.cpp).
core::StatusOr<std::shared_ptr<World::Static>> BuildStatic(std::string_view xml,
                                                           const World::Options& options);
// Seeded obstacles, then the index over everything (world_obstacles.cpp).
void PlaceObstacles(World::Static* s);
void BuildIndex(World::Static* s);
// Pedestrians (world_pedestrians.cpp).
std::vector<World::Walker> SpawnWalkers(const World::Static& s);
void AdvanceWalker(const World::Static& s, double dt_s, World::Walker* w);
// From where it stands, walk around the circle (centre, radius: the walker's centre keeps out
// of it) on the side it is on, then on to where its leg was going.
void StartDetour(Point2 centre, double radius_m, World::Walker* w);
// Queries on the static part alone (world.cpp), used while placing obstacles too.
bool StaticIsDrivable(const World::Static& s, Point2 p);
// Index of a solid overlapping the polygon, or -1.
int StaticSolidOverlapping(const World::Static& s, const std::vector<Point2>& ring);
// Index of a bin overlapping the polygon, or -1.
int StaticBinOverlapping(const World::Static& s, const std::vector<Point2>& ring);

}  // namespace autopilot::sim
