#include "autopilot/sim/world.hpp"

#include <gtest/gtest.h>

#include <GeographicLib/LocalCartesian.hpp>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "osm_writer.hpp"

namespace autopilot::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kLat0 = 52.1;
constexpr double kLon0 = 4.3;
constexpr double kAlt0 = 10.0;
constexpr double kTolM = 0.02;  // OSM stores 1e-7 degrees: about 1 cm

using OsmWriter = testing::OsmWriter;
using testing::Tag;

// A service road along y = 0 from x = -50 to 50, a footway south from (0, 0), a 10 m square
// building (3 levels) at x, y in [10, 20] with an entrance at (15, 10), a deleted building.
std::string SyntheticMap() {
  OsmWriter w;
  const int west = w.Node(-50, 0);
  const int mid = w.Node(0, 0);
  const int east = w.Node(50, 0);
  w.Way({west, mid, east}, Tag("highway", "service"));
  w.Way({mid, w.Node(0, -30)}, Tag("highway", "footway"));
  const int a = w.Node(10, 10), b = w.Node(20, 10), c = w.Node(20, 20), d = w.Node(10, 20);
  const int door = w.Node(15, 10, Tag("entrance", "main"));
  w.Way({a, door, b, c, d, a},
        Tag("building", "university") + Tag("building:levels", "3") + Tag("name", "Test Hall"));
  w.Box(-20, 10, -10, 20, Tag("building", "yes"), "action='delete'");
  w.Way({mid, 9999}, Tag("highway", "footway"));  // a missing node
  w.Node(-30, -5, Tag("amenity", "cafe") + Tag("name", "Corner Cafe"));
  return w.Xml();
}

World::Options EmptyOptions() {
  World::Options o;
  o.origin = {kLat0, kLon0, kAlt0};
  o.parked_cars = o.bins = o.kerbs = o.pedestrians = 0;
  return o;
}

World Synthetic(const World::Options& o = EmptyOptions()) {
  auto w = World::FromOsmXml(SyntheticMap(), o);
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  return std::move(w).value();
}

TEST(WorldTest, EnuConversionAgreesWithGeographicLib) {
  const World world = Synthetic();
  const GeographicLib::LocalCartesian frame(kLat0, kLon0, kAlt0);
  for (const auto& [lat, lon, alt] :
       {std::tuple{52.1, 4.3, 10.0}, std::tuple{52.1031, 4.2957, 42.0},
        std::tuple{52.0962, 4.3044, -3.0}}) {
    double x, y, z;
    frame.Forward(lat, lon, alt, x, y, z);
    const Enu e = world.ToEnu({lat, lon, alt});
    EXPECT_NEAR(e.x_m, x, 1e-9);
    EXPECT_NEAR(e.y_m, y, 1e-9);
    EXPECT_NEAR(e.z_m, z, 1e-9);
    const Geo g = world.ToGeo(e);
    EXPECT_NEAR(g.lat_deg, lat, 1e-12);
    EXPECT_NEAR(g.lon_deg, lon, 1e-12);
    EXPECT_NEAR(g.alt_m, alt, 1e-6);
  }
  // The map's nodes land where they were drawn.
  EXPECT_TRUE(world.IsInsideSolid(10.05, 10.05));
  EXPECT_FALSE(world.IsInsideSolid(9.95, 10.05));
}

TEST(WorldTest, DrivableSurfaceIsTheWaysBufferedByTheirWidth) {
  const World world = Synthetic();
  EXPECT_TRUE(world.IsDrivable(0, 0));
  EXPECT_TRUE(world.IsDrivable(25, 1.95));  // service: 4 m wide
  EXPECT_FALSE(world.IsDrivable(25, 2.05));
  EXPECT_TRUE(world.IsDrivable(51.95, 0));  // round ends
  EXPECT_FALSE(world.IsDrivable(52.05, 0));
  EXPECT_TRUE(world.IsDrivable(0.95, -20));  // footway: 2 m
  EXPECT_FALSE(world.IsDrivable(1.05, -20));
  EXPECT_FALSE(world.IsDrivable(15, 15));  // the building
  EXPECT_FALSE(world.IsDrivable(1e6, 0));  // outside the map
  EXPECT_FALSE(world.IsDrivable(NAN, 0));
  EXPECT_EQ(world.stats().highway_ways, 2);
  EXPECT_EQ(world.stats().missing_node_refs, 1);
  EXPECT_EQ(world.stats().skipped_ways, 1);  // the footway left with one node is not a highway
}

// An export's roads run on for kilometres beyond the campus: the world is the extent around
// the origin, a way cut at its edge, an area that crosses it left out.
TEST(WorldTest, TheExtentCutsWhatLiesBeyondIt) {
  OsmWriter w;
  const int a = w.Node(-40, 0), b = w.Node(0, 0), c = w.Node(40, 0), far = w.Node(60'000, 60'000);
  w.Way({a, b, c, far}, Tag("highway", "residential"));  // runs on for 85 km
  w.Box(10, 10, 20, 20, Tag("building", "yes"));
  w.Box(90, 10, 200, 20, Tag("building", "yes"));  // crosses the edge at x = 100
  w.Node(30'000, 5, Tag("amenity", "cafe") + Tag("name", "Far Cafe"));
  World::Options whole = EmptyOptions();
  const auto refused = World::FromOsmXml(w.Xml(), whole);
  ASSERT_FALSE(refused.ok());  // 60 km: too large an index
  EXPECT_NE(refused.status().message().find("map spans"), std::string::npos);
  World::Options o = EmptyOptions();
  o.extent_m = 100.0;
  const auto world = World::FromOsmXml(w.Xml(), o);
  ASSERT_TRUE(world.ok()) << world.status().ToString();
  EXPECT_TRUE(world->IsDrivable(39.0, 0.0));
  EXPECT_FALSE(world->IsDrivable(70.0, 0.0));  // the cut road ends at its last node inside
  EXPECT_TRUE(world->IsInsideSolid(15.0, 15.0));
  EXPECT_FALSE(world->IsInsideSolid(95.0, 15.0));
  EXPECT_EQ(world->stats().buildings, 1);
  EXPECT_EQ(world->stats().cut_ways, 2);
  for (const Place& p : world->places()) EXPECT_NE(p.name, "Far Cafe");
  o.extent_m = -1.0;
  EXPECT_FALSE(World::FromOsmXml(w.Xml(), o).ok());
}

TEST(WorldTest, RayHitsTheBuildingWallAtItsDistance) {
  const World world = Synthetic();
  const RayHit hit = world.RayCast(15, 0, kPi / 2, 10.5);
  ASSERT_TRUE(hit.hit);
  EXPECT_NEAR(hit.range_m, 10.0, kTolM);
  EXPECT_EQ(hit.kind, HitKind::kBuilding);
  EXPECT_EQ(world.solids()[static_cast<std::size_t>(hit.index)].name, "Test Hall");
  // Oblique: to the corner region of the wall at x = 10 from (0, 15).
  const RayHit side = world.RayCast(0, 12, 0.0, 10.5);
  ASSERT_TRUE(side.hit);
  EXPECT_NEAR(side.range_m, 10.0, kTolM);
  const double a = std::atan2(10.0, 5.0);  // (15, 0) -> (20, 10): the corner
  EXPECT_NEAR(world.RayCast(15, 0, a + 0.01, 20).range_m, 10.0 / std::sin(a + 0.01), kTolM);
  EXPECT_FALSE(world.RayCast(15, 0, a - 0.01, 20).hit) << "just past the corner";
  EXPECT_FALSE(world.RayCast(15, 0, kPi / 2, 9.9).hit) << "wall beyond max range";
  EXPECT_FALSE(world.RayCast(15, 0, kPi / 2, 10.5, /*scan_height_m=*/9.5).hit) << "above roof";
  const RayHit inside = world.RayCast(15, 15, 0.0, 10);
  ASSERT_TRUE(inside.hit);
  EXPECT_NEAR(inside.range_m, 5.0, kTolM);
}

TEST(WorldTest, NoReturnInOpenSpaceAndThroughDeletedObjects) {
  const World world = Synthetic();
  for (int k = 0; k < 360; ++k) {
    const double angle = k * kPi / 180;
    EXPECT_FALSE(world.RayCast(-40, -20, angle, 10).hit) << angle;
  }
  EXPECT_FALSE(world.RayCast(-15, 0, kPi / 2, 30).hit) << "action=delete building is solid";
  EXPECT_GE(world.stats().deleted_objects, 1);
  EXPECT_EQ(world.stats().buildings, 1);
  EXPECT_FALSE(world.RayCast(0, 0, NAN, 10).hit);
  EXPECT_FALSE(world.RayCast(1e7, 1e7, 3.0, 1e9).hit);  // from far outside: no hang, no return
  EXPECT_TRUE(world.RayCast(-1e4, 15, 0.0, 2e4).hit);   // from outside the grid into the wall
}

TEST(WorldTest, FootprintReportsCollisionsAndLeavingTheSurface) {
  const World world = Synthetic();
  FootprintCheck on_road = world.FootprintCollides(0, 0, 0, 0.45, 0.34);
  EXPECT_FALSE(on_road.collides);
  EXPECT_FALSE(on_road.off_drivable);
  FootprintCheck edge = world.FootprintCollides(25, 1.9, 0, 0.45, 0.34);
  EXPECT_FALSE(edge.collides);
  EXPECT_TRUE(edge.off_drivable);
  FootprintCheck wall = world.FootprintCollides(15, 9.9, kPi / 2, 0.45, 0.34);
  EXPECT_TRUE(wall.collides);
  EXPECT_EQ(wall.kind, HitKind::kBuilding);
  EXPECT_FALSE(world.FootprintCollides(15, 9.7, kPi / 2, 0.45, 0.34).collides);  // 7.5 cm gap
  EXPECT_FALSE(world.FootprintCollides(NAN, 0, 0, 0.45, 0.34).collides);
}

TEST(WorldTest, SkyVisibilityMatchesTheWallElevationPerDirection) {
  World::Options o = EmptyOptions();
  o.sky_directions = 71;  // no azimuth exactly through a corner
  const World world = Synthetic(o);
  // From (15, 5) only the south wall y = 10, x in [10, 20] masks (the nearest wall is the
  // highest elevation; all walls are 9 m).
  double expected = 0.0;
  for (int k = 0; k < o.sky_directions; ++k) {
    const double az = 2 * kPi * k / o.sky_directions;
    double e = 0.0;
    if (std::sin(az) > 0) {
      const double t = 5.0 / std::sin(az);
      const double x = 15 + t * std::cos(az);
      if (x >= 10 && x <= 20) e = std::atan((9.0 - o.antenna_height_m) / t);
    }
    expected += 1.0 - std::sin(e);
  }
  expected /= o.sky_directions;
  EXPECT_NEAR(world.SkyVisibility(15, 5), expected, 2e-3);
  EXPECT_LT(world.SkyVisibility(15, 5), world.SkyVisibility(15, -20));
  EXPECT_EQ(world.SkyVisibility(15, 15), 0.0);  // inside
  EXPECT_NEAR(world.SkyVisibility(-45, -25), 1.0, 0.02);
}

TEST(WorldTest, FindsPlacesCaseInsensitively) {
  const World world = Synthetic();
  auto hall = world.FindPlace("test HALL");
  ASSERT_TRUE(hall.has_value());
  EXPECT_EQ(hall->name, "Test Hall");
  EXPECT_EQ(hall->kind, "building=university");
  EXPECT_NEAR(hall->position.x_m, 15, kTolM);
  EXPECT_NEAR(hall->position.y_m, 15, kTolM);
  ASSERT_TRUE(hall->entrance.has_value());
  EXPECT_NEAR(hall->entrance->y_m, 10, kTolM);
  auto cafe = world.FindPlace("corner cafe");
  ASSERT_TRUE(cafe.has_value());
  EXPECT_EQ(cafe->kind, "amenity=cafe");
  EXPECT_NEAR(cafe->position.x_m, -30, kTolM);
  EXPECT_FALSE(world.FindPlace("Nowhere").has_value());
}

TEST(WorldTest, BadInputIsAnErrorNotACrash) {
  EXPECT_FALSE(World::FromOsmXml("<osm version='0.6'><node id='1' lat='x'", EmptyOptions()).ok());
  EXPECT_FALSE(World::FromOsmXml("not xml at all \x01\x02", EmptyOptions()).ok());
  const std::string full = SyntheticMap();
  for (std::size_t cut = 0; cut < full.size(); cut += 97) {
    auto w = World::FromOsmXml(full.substr(0, cut), EmptyOptions());
    if (w.ok()) {
      EXPECT_LE(w->stats().buildings, 1);
    }
  }
  // Corrupted bytes: an error or a smaller world, never a crash (run under ASan/UBSan too).
  std::uint64_t lcg = 12345;
  for (int trial = 0; trial < 200; ++trial) {
    std::string mutated = full;
    for (int k = 0; k < 8; ++k) {
      lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
      mutated[static_cast<std::size_t>(lcg >> 33) % mutated.size()] =
          static_cast<char>((lcg >> 17) & 0xFF);
    }
    World::Options o = EmptyOptions();
    o.pedestrians = 2;
    o.bins = 2;
    auto w = World::FromOsmXml(mutated, o);
    if (w.ok()) {
      w->Step(1.0);
      (void)w->RayCast(0, 0, 1.0, 10);
    }
  }
  World::Options bad = EmptyOptions();
  bad.grid_cell_m = 0.0;
  EXPECT_FALSE(World::FromOsmXml(full, bad).ok());
  EXPECT_EQ(World::FromOsmFile("/nonexistent/map.osm", EmptyOptions()).status().code(),
            core::StatusCode::kNotFound);
}

TEST(WorldTest, ObstaclesAreSeededAndCollide) {
  World::Options o = EmptyOptions();
  o.parked_cars = 4;
  o.bins = 6;
  o.kerbs = 4;
  const World a = Synthetic(o);
  const World b = Synthetic(o);
  o.seed = 2;
  const World c = Synthetic(o);
  EXPECT_EQ(a.stats().parked_cars, 4);
  EXPECT_EQ(a.stats().bins, 6);
  EXPECT_EQ(a.stats().kerbs, 4);
  ASSERT_EQ(a.solids().size(), b.solids().size());
  bool differs = false;
  for (std::size_t i = 0; i < a.solids().size(); ++i) {
    EXPECT_EQ(a.solids()[i].ring[0].x_m, b.solids()[i].ring[0].x_m);
    differs = differs || c.solids().size() != a.solids().size() ||
              c.solids()[i].ring[0].x_m != a.solids()[i].ring[0].x_m;
  }
  EXPECT_TRUE(differs) << "another seed, another placement";

  for (std::size_t i = 0; i < a.solids().size(); ++i) {
    const Solid& s = a.solids()[i];
    if (s.kind == HitKind::kBuilding) continue;
    double cx = 0, cy = 0;
    for (const Point2& p : s.ring) {
      cx += p.x_m / 4;
      cy += p.y_m / 4;
    }
    const FootprintCheck hit = a.FootprintCollides(cx, cy, 0.3, 0.45, 0.34);
    EXPECT_TRUE(hit.collides);
    EXPECT_EQ(hit.kind, s.kind);
    EXPECT_EQ(hit.index, static_cast<int>(i));
    if (s.kind == HitKind::kKerb) {
      for (const Point2& p : s.ring) EXPECT_FALSE(a.IsDrivable(p.x_m, p.y_m));
      // Below the lidar plane, a kerb is hit only by a low scan.
      EXPECT_FALSE(a.IsInsideSolid(0, 0));
    }
  }
  for (std::size_t i = 0; i < a.bins().size(); ++i) {
    const Circle& bin = a.bins()[i];
    const FootprintCheck hit = a.FootprintCollides(bin.centre.x_m, bin.centre.y_m, 0, 0.45, 0.34);
    EXPECT_TRUE(hit.collides);
    EXPECT_EQ(hit.kind, HitKind::kBin);
    // A ray from 3 m away towards the bin returns at its surface.
    const RayHit r = a.RayCast(bin.centre.x_m - 3, bin.centre.y_m, 0.0, 10);
    ASSERT_TRUE(r.hit);
    EXPECT_NEAR(r.range_m, 3 - bin.radius_m, 1e-6);
  }
}

TEST(WorldTest, PedestriansAreReproducibleMoveAndStayOnTheWays) {
  World::Options o = EmptyOptions();
  o.pedestrians = 6;
  o.seed = 7;
  World a = Synthetic(o);
  World b = Synthetic(o);
  World coarse = Synthetic(o);
  o.seed = 8;
  World other = Synthetic(o);
  ASSERT_EQ(a.pedestrians().size(), 6u);
  const std::vector<Circle> start = a.pedestrians();
  for (int i = 0; i < 600; ++i) {
    a.Step(0.05);
    b.Step(0.05);
    other.Step(0.05);
    for (const Circle& p : a.pedestrians()) {
      ASSERT_TRUE(a.IsDrivable(p.centre.x_m, p.centre.y_m)) << p.centre.x_m << " " << p.centre.y_m;
    }
  }
  coarse.Step(7.0);
  coarse.Step(23.0);
  EXPECT_NEAR(a.time_s(), 30.0, 1e-9);
  double moved = 0.0;
  double vs_other = 0.0;
  for (std::size_t i = 0; i < 6; ++i) {
    const Point2 p = a.pedestrians()[i].centre;
    EXPECT_EQ(p.x_m, b.pedestrians()[i].centre.x_m);
    EXPECT_EQ(p.y_m, b.pedestrians()[i].centre.y_m);
    EXPECT_NEAR(p.x_m, coarse.pedestrians()[i].centre.x_m, 1e-6) << "depends on step size";
    EXPECT_NEAR(p.y_m, coarse.pedestrians()[i].centre.y_m, 1e-6);
    moved += std::hypot(p.x_m - start[i].centre.x_m, p.y_m - start[i].centre.y_m);
    vs_other += std::hypot(p.x_m - other.pedestrians()[i].centre.x_m,
                           p.y_m - other.pedestrians()[i].centre.y_m);
  }
  EXPECT_GT(moved, 6 * 3.0);
  EXPECT_GT(vs_other, 1.0);

  // A ray and a footprint see them.
  const Circle p = a.pedestrians()[0];
  const RayHit r = a.RayCast(p.centre.x_m, p.centre.y_m - 2.0, kPi / 2, 10);
  ASSERT_TRUE(r.hit);
  EXPECT_EQ(r.kind, HitKind::kPedestrian);
  EXPECT_NEAR(r.range_m, 2.0 - p.radius_m, 1e-6);
  EXPECT_EQ(a.FootprintCollides(p.centre.x_m, p.centre.y_m, 0, 0.45, 0.34).kind,
            HitKind::kPedestrian);
}

// Giving way (SetKeepOut): a walker meeting the robot's circle stops outside it; kept waiting
// pedestrian_patience_s, they walk around it at the pass radius and go on; without a pass
// radius they wait for as long as the circle stays.
struct KeptWalker {
  double wait_start_s = -1.0;   // when they stopped
  double moved_again_s = -1.0;  // when they moved on
  double min_distance_m = 1e9;  // their centre to the circle's, from the start
  double walked_after_m = 0.0;  // path length once moving again
};

// One walker who never pauses or crosses, patient for 3 s.
World::Options OneWalker() {
  World::Options o = EmptyOptions();
  o.pedestrians = 1;
  o.seed = 3;
  o.pedestrian_max_pause_s = 0.0;
  o.pedestrian_cross_probability = 0.0;
  o.pedestrian_patience_s = 3.0;
  return o;
}

KeptWalker MeetTheCircle(double pass_radius_m, double for_s) {
  const World::Options o = OneWalker();
  World world = Synthetic(o);
  const Point2 p0 = world.pedestrians()[0].centre;
  world.Step(0.1);
  const Point2 p1 = world.pedestrians()[0].centre;
  const double step = std::hypot(p1.x_m - p0.x_m, p1.y_m - p0.y_m);
  EXPECT_GT(step, 0.05);
  // The robot 1.2 m ahead on the walker's line: they walk 0.35 m more, to 0.6 + 0.25 m off.
  Circle robot;
  robot.centre = {p1.x_m + 1.2 * (p1.x_m - p0.x_m) / step, p1.y_m + 1.2 * (p1.y_m - p0.y_m) / step};
  robot.radius_m = 0.6;
  world.SetKeepOut(robot, pass_radius_m);
  KeptWalker k;
  Point2 last = p1;
  for (int i = 1; i <= static_cast<int>(for_s / 0.01); ++i) {
    world.Step(0.01);
    const Point2 p = world.pedestrians()[0].centre;
    const double moved = std::hypot(p.x_m - last.x_m, p.y_m - last.y_m);
    k.min_distance_m =
        std::min(k.min_distance_m, std::hypot(p.x_m - robot.centre.x_m, p.y_m - robot.centre.y_m));
    if (moved < 1e-9 && k.wait_start_s < 0) k.wait_start_s = i * 0.01;
    if (moved > 1e-9 && k.wait_start_s >= 0 && k.moved_again_s < 0) k.moved_again_s = i * 0.01;
    if (k.moved_again_s >= 0) k.walked_after_m += moved;
    last = p;
  }
  return k;
}

TEST(WorldTest, AWalkerKeptWaitingByTheRobotWalksAroundIt) {
  const KeptWalker k = MeetTheCircle(0.45, 15.0);
  ASSERT_GE(k.wait_start_s, 0.0) << "never stopped for the circle";
  EXPECT_NEAR(k.wait_start_s, 0.35 / 0.8, 0.35 / 0.8);  // at walking speed 0.8-1.5 m/s
  ASSERT_GE(k.moved_again_s, 0.0) << "still waiting after 15 s";
  EXPECT_NEAR(k.moved_again_s - k.wait_start_s, 3.0, 0.05);  // pedestrian_patience_s
  EXPECT_GE(k.min_distance_m, 0.45 + 0.25 - 1e-6);           // the pass radius and their own
  EXPECT_GT(k.walked_after_m, 5.0);

  const KeptWalker still = MeetTheCircle(0.0, 30.0);
  ASSERT_GE(still.wait_start_s, 0.0);
  EXPECT_LT(still.moved_again_s, 0.0) << "moved at " << still.moved_again_s << " s";
  EXPECT_GE(still.min_distance_m, 0.6 + 0.25 - 1e-6);
}

// The robot waiting where the walker's leg ends (on their node, at a door): they walk around it
// and on from past it, not round and round it for as long as it stays.
TEST(WorldTest, AWalkerWhoseLegEndsAtTheRobotGoesOnPastIt) {
  const World::Options o = OneWalker();
  // Where the first leg ends: the first turn of a walker left alone.
  World alone = Synthetic(o);
  Point2 end{};
  Point2 last = alone.pedestrians()[0].centre;
  Point2 step{0.0, 0.0};
  for (int i = 0; i < 20000; ++i) {
    alone.Step(0.01);
    const Point2 p = alone.pedestrians()[0].centre;
    const Point2 d{p.x_m - last.x_m, p.y_m - last.y_m};
    const double n = std::hypot(d.x_m, d.y_m), m = std::hypot(step.x_m, step.y_m);
    if (n > 1e-9 && m > 1e-9 && (d.x_m * step.x_m + d.y_m * step.y_m) / (n * m) < 0.94) {
      end = last;
      break;
    }
    if (n > 1e-9) step = d;
    last = p;
  }
  ASSERT_TRUE(std::hypot(end.x_m, end.y_m) > 0.0) << "the walker never turned";
  World world = Synthetic(o);
  Circle robot;
  robot.centre = end;
  robot.radius_m = 0.6;
  world.SetKeepOut(robot, 0.45);
  double min_m = 1e9, far_m = 0.0;
  double arrived_s = -1.0;  // when they first stood within 1 m of it
  for (int i = 0; i < 20000; ++i) {
    world.Step(0.01);
    const Point2 p = world.pedestrians()[0].centre;
    const double d = std::hypot(p.x_m - end.x_m, p.y_m - end.y_m);
    min_m = std::min(min_m, d);
    if (d < 1.0 && arrived_s < 0) arrived_s = i * 0.01;
    if (arrived_s >= 0 && i * 0.01 > arrived_s + 30.0) far_m = std::max(far_m, d);
  }
  ASSERT_GE(arrived_s, 0.0) << "never reached the robot";
  EXPECT_GE(min_m, 0.45 + 0.25 - 1e-6);
  EXPECT_GT(far_m, 3.0) << "still circling the robot 30 s after reaching it";
}

// A crossing leg runs straight across the road (velocity normal to it); walking never does.
int CrossingSteps(double cross_probability) {
  World::Options o = EmptyOptions();
  o.pedestrians = 8;
  o.pedestrian_cross_probability = cross_probability;
  World world = Synthetic(o);
  int crossing = 0;
  for (int i = 0; i < 3000; ++i) {
    const std::vector<Circle> before = world.pedestrians();
    world.Step(0.05);
    for (std::size_t k = 0; k < before.size(); ++k) {
      const Point2 a = before[k].centre;
      const Point2 b = world.pedestrians()[k].centre;
      const bool on_road_away_from_footway = std::abs(b.y_m) <= 2.0 && std::abs(b.x_m) > 1.5;
      if (on_road_away_from_footway && std::abs(b.x_m - a.x_m) < 1e-6 &&
          std::abs(b.y_m - a.y_m) > 0.02) {
        ++crossing;
      }
    }
  }
  return crossing;
}

TEST(WorldTest, PedestriansCrossRoadsAtNodes) {
  EXPECT_GT(CrossingSteps(1.0), 20);
  EXPECT_EQ(CrossingSteps(0.0), 0);
}

}  // namespace
}  // namespace autopilot::sim
