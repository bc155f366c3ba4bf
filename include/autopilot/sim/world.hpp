#pragma once
// The simulated world of one site, built from its OSM map: the drivable surface (highway ways
// buffered by a width per type, plus parking areas), solid buildings, seeded static obstacles
// (parked cars, bins, kerbs) and pedestrians that walk along and across the ways; with the
// queries the vehicle and sensor models need (drivable, ray cast, footprint collision, sky
// visibility, named places).
//
// Units and frames: metres, radians, seconds. Positions are in the ENU `map` frame anchored at
// the site's geographic origin (GeographicLib::LocalCartesian, WGS84); x east, y north, angles
// counter-clockwise from +x. Heights are above the map's z = 0 ground plane.
//
// Thread safety: const queries may run concurrently with each other; Step() must not run
// concurrently with anything. Copies are cheap (the static geometry is shared, immutable) and
// independent in their pedestrians.
//
// Determinism: everything random (obstacle placement, pedestrians) comes from Options::seed
// through the world's own generator, so a seed gives the same world with any standard library.
// Pedestrian positions depend only on the total time stepped, not on how it was split.
//
// Edges: OSM objects the map marks action=delete (JOSM) are skipped; ways with fewer than two
// known nodes, unclosed buildings and nodes with invalid locations are skipped and counted in
// stats(). Multipolygon relations are not read. Queries outside the map's bounds see nothing:
// not drivable, no return, open sky. A ray starting inside a solid returns the distance to its
// wall. Non-finite query arguments give "not drivable", no return, no collision, sky 0.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/sim/site.hpp"

namespace autopilot::sim {

struct Point2 {
  double x_m = 0.0;
  double y_m = 0.0;
};

struct Enu {
  double x_m = 0.0;  // east
  double y_m = 0.0;  // north
  double z_m = 0.0;  // up
};

struct Geo {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double alt_m = 0.0;  // ellipsoidal height
};

// What a ray or a footprint touched.
enum class HitKind : std::uint8_t {
  kNone = 0,
  kBuilding,
  kParkedCar,
  kKerb,
  kBin,
  kPedestrian,
};
const char* HitKindName(HitKind kind);

struct RayHit {
  bool hit = false;      // false: no return within max_range_m
  double range_m = 0.0;  // distance from the ray origin to the surface, when hit
  HitKind kind = HitKind::kNone;
  int index = -1;  // into solids() (building, car, kerb), bins() or pedestrians()
};

struct FootprintCheck {
  bool collides = false;  // the footprint overlaps a building, obstacle or pedestrian
  HitKind kind = HitKind::kNone;
  int index = -1;             // as in RayHit; the first thing found
  bool off_drivable = false;  // a corner, edge midpoint or the centre is off the surface;
                              // reported separately, it is not a collision
};

// A closed polygon that blocks rays and footprints (counter-clockwise, not repeating its first
// vertex).
struct Solid {
  HitKind kind = HitKind::kBuilding;
  std::vector<Point2> ring;
  double height_m = 0.0;  // top above ground
  std::string name;       // OSM name, empty for obstacles
};

struct Circle {
  Point2 centre;
  double radius_m = 0.0;
  double height_m = 0.0;
};

// A named OSM object (not a highway way): building, amenity node, gate, parking, ...
struct Place {
  std::string name;
  std::string kind;  // the main tag, "amenity=library", "building=dormitory", "barrier=gate"
  Point2 position;   // node position, or the area centroid of a closed way
  std::optional<Point2> entrance;  // an entrance=main (else any entrance=*) node on its outline
};

// One buffered highway segment of the drivable surface.
struct DrivableSegment {
  Point2 a;
  Point2 b;
  double half_width_m = 0.0;
  int way_index = -1;  // into way_types()
};

// An obstacle placed where the caller says (a campaign's parked obstacle on a route): a box of
// length_m (along yaw_rad) x width_m x height_m centred at (x_m, y_m), solid like a parked car.
struct PlacedBox {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double length_m = 0.5;  // (0, 20]
  double width_m = 0.5;   // (0, 5]
  double height_m = 1.0;  // (0, 10]
};

struct WorldStats {
  int highway_ways = 0;
  int drivable_segments = 0;
  int undrivable_ways = 0;  // highway type without width, or width 0 (steps)
  int buildings = 0;
  int drivable_areas = 0;  // amenity=parking areas
  int places = 0;
  int duplicate_place_names = 0;
  int deleted_objects = 0;    // action=delete, skipped
  int missing_node_refs = 0;  // way refs to nodes not in the file, skipped
  int skipped_ways = 0;       // fewer than 2 usable nodes, unclosed building
  int cut_ways = 0;           // ways reaching beyond Options::extent_m (cut there, areas dropped)
  int parked_cars = 0;        // placed; fewer than asked when the map has no room
  int kerbs = 0;
  int bins = 0;
  int pedestrians = 0;
  int placed_boxes = 0;           // of Options::placed_boxes; one on a building is skipped
  double highway_length_m = 0.0;  // sum over drivable segments
};

class World {
 public:
  struct Options {
    GeoOrigin origin;                                                 // of the ENU frame
    std::map<std::string, double> way_width_m = DefaultWayWidthsM();  // [0, 30] m per type
    double building_level_height_m = 3.0;    // per building:levels, (0, 10] m
    double building_default_height_m = 6.0;  // no height, no levels, (0, 300] m

    std::uint64_t seed = 1;  // all placement and pedestrian choices
    int parked_cars = 20;    // [0, 10000], on service-road sides and in parking areas
    int bins = 30;           // [0, 10000], at way edges
    int kerbs = 20;          // [0, 10000], kerb stones just off road edges
    int pedestrians = 10;    // [0, 10000]
    // Placed before the seeded obstacles (which then keep clear of them), as kParkedCar
    // solids; at most 1000. Empty by default: the seeded world is unchanged.
    std::vector<PlacedBox> placed_boxes;

    double parked_car_length_m = 4.4;       // (0, 20]
    double parked_car_width_m = 1.8;        // (0, 5]
    double parked_car_height_m = 1.5;       // (0, 10]
    double bin_radius_m = 0.3;              // (0, 2]
    double bin_height_m = 1.0;              // (0, 5]
    double kerb_length_m = 3.0;             // (0, 50]
    double kerb_width_m = 0.15;             // (0, 2]
    double kerb_height_m = 0.12;            // (0, 1]; below the lidar plane: the lidar misses it
    double pedestrian_radius_m = 0.25;      // (0, 2]
    double pedestrian_height_m = 1.7;       // (0, 3]
    double pedestrian_min_speed_mps = 0.8;  // (0, max]
    double pedestrian_max_speed_mps = 1.5;  // [min, 5]
    double pedestrian_cross_probability = 0.25;  // chance to cross a road at a node, [0, 1]
    double pedestrian_max_pause_s = 4.0;         // pause drawn in [0, this] at a node, [0, 60]
    double pedestrian_cross_min_width_m = 3.0;   // crossing only ways at least this wide, >= 0
    // A walker kept waiting this long by the keep-out (SetKeepOut) walks around it, [0, 600]:
    // nobody stands in front of a stopped robot on a footway for a minute.
    double pedestrian_patience_s = 4.0;

    double lidar_height_m = 0.2;  // scan plane of RayCast without a height, [0, 10]
    double grid_cell_m = 2.0;     // spatial index cell edge, [0.25, 50]
    // The world is the square of +-this around the origin: what lies outside (the far ends of
    // an export's long roads and boundaries) is left out; a way is cut at its edge, an area
    // that crosses it is dropped. 0 = the whole map. [0, 20000]
    double extent_m = 0.0;
    int sky_directions = 36;                  // azimuths sampled by SkyVisibility, [4, 720]
    double sky_range_m = 150.0;               // buildings farther than this do not block, (0, 2000]
    double antenna_height_m = 0.3;            // GNSS antenna above ground, [0, 10]
    std::int64_t max_file_bytes = 256 << 20;  // larger map files are refused, > 0

    core::Status Validate() const;
  };

  // Reads and builds. NotFound for a missing file; InvalidArgument for a bad file or Options.
  static core::StatusOr<World> FromOsmFile(const std::string& path, const Options& options);
  // The same from the text of an OSM XML 0.6 file.
  static core::StatusOr<World> FromOsmXml(std::string_view xml, const Options& options);

  // --- frames ------------------------------------------------------------------------------
  Enu ToEnu(const Geo& geo) const;
  Geo ToGeo(const Enu& enu) const;

  // --- pedestrians ---------------------------------------------------------------------------
  // Advances the pedestrians by dt_s (>= 0; negative or non-finite does nothing).
  void Step(double dt_s);
  // Pedestrians that would step closer into this circle (plus their own radius) wait instead:
  // people giving way to the robot. One kept waiting pedestrian_patience_s walks around it,
  // keeping pass_radius_m (plus their radius) from its centre, on the side they are on, then
  // goes on where they were going; pass_radius_m 0: they wait for as long as it takes. Unset
  // (the default) they walk blind, and their positions depend only on the total time stepped;
  // set, they depend on the circle over time too.
  void SetKeepOut(std::optional<Circle> keep_out, double pass_radius_m = 0.0) {
    keep_out_ = keep_out;
    pass_radius_m_ = pass_radius_m;
  }
  double time_s() const { return time_s_; }
  // A person who walks blind (not giving way) from `from` to `to` at speed_mps (> 0), starting
  // now, and is gone once there: a scripted step-out into the car's path. While walking, one of
  // pedestrians(), after the seeded walkers.
  void AddCrossing(Point2 from, Point2 to, double speed_mps);
  // Pedestrian i as a circle at the current time.
  const std::vector<Circle>& pedestrians() const { return pedestrian_circles_; }

  // --- queries -------------------------------------------------------------------------------
  // On the buffered ways or in a parking area.
  bool IsDrivable(double x_m, double y_m) const;
  // Inside a building or static obstacle polygon (not bins, not pedestrians).
  bool IsInsideSolid(double x_m, double y_m) const;
  // First surface along the ray whose top is above the scan plane: buildings, parked cars,
  // kerbs (low), bins, pedestrians. max_range_m <= 0 or non-finite gives no return.
  RayHit RayCast(double x_m, double y_m, double angle_rad, double max_range_m) const;
  RayHit RayCast(double x_m, double y_m, double angle_rad, double max_range_m,
                 double scan_height_m) const;
  // A rectangle length_m (along yaw) x width_m centred at (x_m, y_m).
  FootprintCheck FootprintCollides(double x_m, double y_m, double yaw_rad, double length_m,
                                   double width_m) const;
  // Fraction of the sky hemisphere above the antenna not hidden by buildings, [0, 1] (solid
  // angle weighted: a direction masked up to elevation e keeps 1 - sin(e)). 0 inside a solid.
  double SkyVisibility(double x_m, double y_m) const;
  // Case-insensitive exact name match.
  std::optional<Place> FindPlace(std::string_view name) const;

  // --- contents ------------------------------------------------------------------------------
  const std::vector<Place>& places() const;
  const std::vector<Solid>& solids() const;  // buildings, then parked cars, then kerbs
  const std::vector<Circle>& bins() const;
  const std::vector<DrivableSegment>& drivable_segments() const;
  const std::vector<std::string>& way_types() const;  // highway=* value per way index
  Point2 bounds_min() const;
  Point2 bounds_max() const;
  const WorldStats& stats() const;
  const Options& options() const;

  struct Static;  // the immutable geometry and its index (src/sim/world)
  struct Walker;  // one pedestrian's state

  World(World&&) noexcept;
  World& operator=(World&&) noexcept;
  World(const World&);
  World& operator=(const World&);
  ~World();

 private:
  explicit World(std::shared_ptr<const Static> s);
  void RefreshCircles();

  std::shared_ptr<const Static> static_;
  std::vector<Walker> walkers_;
  struct Crossing {
    Point2 from;
    Point2 to;
    double duration_s = 0.0;
    double elapsed_s = 0.0;
  };
  std::vector<Crossing> crossings_;
  std::vector<Circle> pedestrian_circles_;
  double time_s_ = 0.0;
  std::optional<Circle> keep_out_;
  double pass_radius_m_ = 0.0;
};

// World options from a site's settings and a seed.
World::Options WorldOptionsFromSite(const SiteConfig& site, std::uint64_t seed);

}  // namespace autopilot::sim
