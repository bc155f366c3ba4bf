// sim::World on the shipped campus: the map and the seeded world are consistent with each other.

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "autopilot/sim/site.hpp"
#include "autopilot/sim/world.hpp"

namespace autopilot::sim {
namespace {

class CampusWorldTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto site = LoadSite(std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/site.toml");
    ASSERT_TRUE(site.ok()) << site.status().ToString();
    site_ = new SiteConfig(*site);
    auto world = World::FromOsmFile(site->map_path, WorldOptionsFromSite(*site, 1));
    ASSERT_TRUE(world.ok()) << world.status().ToString();
    world_ = new World(std::move(world).value());
  }
  static void TearDownTestSuite() {
    delete world_;
    delete site_;
  }
  static SiteConfig* site_;
  static World* world_;
};
SiteConfig* CampusWorldTest::site_ = nullptr;
World* CampusWorldTest::world_ = nullptr;

TEST_F(CampusWorldTest, PlacesEveryObstacleAndPedestrianTheSiteAsksFor) {
  const WorldStats& s = world_->stats();
  EXPECT_EQ(s.parked_cars, site_->parked_cars);
  EXPECT_EQ(s.bins, site_->bins);
  EXPECT_EQ(s.kerbs, site_->kerbs);
  EXPECT_EQ(s.pedestrians, site_->pedestrians);
  EXPECT_GE(s.buildings, 13);
  EXPECT_EQ(s.drivable_areas, 2);
  EXPECT_GE(s.highway_length_m, 2000.0);
  EXPECT_EQ(s.undrivable_ways, 1);  // the steps
  EXPECT_EQ(s.deleted_objects + s.missing_node_refs + s.skipped_ways + s.duplicate_place_names, 0);
  EXPECT_GE(s.places, 15);
}

TEST_F(CampusWorldTest, NoCentrelineRunsThroughASolid) {
  // Every 0.5 m of every centreline is free of buildings and obstacles; the ends are left out,
  // where a footway meets an entrance node on a building wall.
  for (const DrivableSegment& seg : world_->drivable_segments()) {
    const double len = std::hypot(seg.b.x_m - seg.a.x_m, seg.b.y_m - seg.a.y_m);
    for (double t = 0.5; t <= len - 0.5; t += 0.5) {
      const double x = seg.a.x_m + (seg.b.x_m - seg.a.x_m) * t / len;
      const double y = seg.a.y_m + (seg.b.y_m - seg.a.y_m) * t / len;
      EXPECT_FALSE(world_->IsInsideSolid(x, y)) << x << ", " << y;
    }
  }
}

TEST_F(CampusWorldTest, NamedPlacesAreReachable) {
  for (const char* name :
       {"Main Gate", "hale library", "Refectory", "Bookends Cafe", "Sports Hall", "Birch House",
        "Car Park West", "Gatehouse", "Lecture Hall Centre", "Chemistry Laboratories"}) {
    const auto place = world_->FindPlace(name);
    ASSERT_TRUE(place.has_value()) << name;
    const Point2 target = place->entrance.value_or(place->position);
    const bool inside_building = world_->IsInsideSolid(target.x_m, target.y_m);
    if (place->entrance || place->kind == "barrier=gate" || place->kind == "amenity=parking") {
      EXPECT_TRUE(world_->IsDrivable(target.x_m, target.y_m)) << name;
    } else {
      EXPECT_TRUE(inside_building) << name << " (a node inside its building)";
    }
  }
}

TEST_F(CampusWorldTest, SkyIsOpenOnTheRingAndNarrowBetweenBuildings) {
  const auto gate = world_->FindPlace("Main Gate");
  ASSERT_TRUE(gate.has_value());
  const double open = world_->SkyVisibility(gate->position.x_m, gate->position.y_m);
  // Library Road runs between the Hale Library and the Main Building: lower sky.
  const double street = world_->SkyVisibility(0.0, -45.0);
  EXPECT_GT(open, 0.95);
  EXPECT_LT(street, open - 0.05);
  EXPECT_GT(street, 0.3);
}

TEST_F(CampusWorldTest, PedestriansStayOnTheWays) {
  World world = *world_;  // a copy: the shared one stays at t = 0
  double walked_m = 0.0;
  for (int i = 0; i < 1200; ++i) {
    const std::vector<Circle> before = world.pedestrians();
    world.Step(0.1);
    for (std::size_t k = 0; k < before.size(); ++k) {
      const Point2 p = world.pedestrians()[k].centre;
      ASSERT_TRUE(world.IsDrivable(p.x_m, p.y_m))
          << "pedestrian " << k << " at t " << world.time_s();
      const double step_m = std::hypot(p.x_m - before[k].centre.x_m, p.y_m - before[k].centre.y_m);
      EXPECT_LE(step_m, 0.1 * world.options().pedestrian_max_speed_mps + 1e-9);
      walked_m += step_m;
    }
  }
  // 16 walkers for 120 s at 0.8-1.5 m/s, with pauses.
  EXPECT_GT(walked_m, 16 * 120 * 0.5);
}

}  // namespace
}  // namespace autopilot::sim
