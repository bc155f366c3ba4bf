// WallClearance against hand-made walls: a way drawn along a facade (through its corners and
// 0.3 m off it), a way drawn through a building, a passage too narrow to clear both walls, and
// the ends that must not move.

#include "autopilot/mapping/route_clearance.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace autopilot::mapping {
namespace {

using Vec2 = Eigen::Vector2d;
using Ring = std::vector<Vec2>;

// A 20 m x 10 m building whose south facade is y = 0, x in [0, 20].
Ring Building(double x0 = 0.0, double y0 = 0.0, double w = 20.0, double h = 10.0) {
  return {{x0, y0}, {x0 + w, y0}, {x0 + w, y0 + h}, {x0, y0 + h}};
}

std::vector<Vec2> Line(Vec2 a, Vec2 b) { return {a, b}; }

WallClearance Make(const std::vector<Ring>& rings, double clearance = 0.8) {
  WallClearance::Options o;
  o.clearance_m = clearance;
  auto c = WallClearance::Create(rings, o);
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return std::move(c).value();
}

// Along the route between its faded ends, every point at least `want` from every wall.
double MinDistanceInside(const WallClearance& c, const std::vector<Vec2>& route, double fade_m) {
  double along = 0.0, total = 0.0;
  for (std::size_t i = 1; i < route.size(); ++i) total += (route[i] - route[i - 1]).norm();
  double least = 1e9;
  for (std::size_t i = 0; i < route.size(); ++i) {
    if (i > 0) along += (route[i] - route[i - 1]).norm();
    if (along < fade_m + 1.5 || along > total - fade_m - 1.5) continue;  // + the smoothing
    least = std::min(least, c.SignedDistance(route[i]));
  }
  return least;
}

TEST(WallClearanceTest, AWayAlongTheFacadeIsMovedOffIt) {
  const WallClearance c = Make({Building()});
  for (const double off : {0.3, 0.0, -0.2}) {  // beside, on, and just inside the facade
    const std::vector<Vec2> way = Line({-5.0, -off}, {25.0, -off});
    const std::vector<Vec2> out = c.Apply(way);
    ASSERT_GT(out.size(), 50u);  // densified every 0.5 m
    EXPECT_GE(MinDistanceInside(c, out, 3.0), 0.8 - 1e-6) << "way at y = " << -off;
    // Moved away from the building (south), never further than it needed.
    for (const Vec2& p : out) EXPECT_GE(p.y(), -0.8 - 1e-6) << p.transpose();
    // The ends stay where they are.
    EXPECT_NEAR((out.front() - way.front()).norm(), 0.0, 1e-9);
    EXPECT_NEAR((out.back() - way.back()).norm(), 0.0, 1e-9);
  }
}

TEST(WallClearanceTest, AWayClearOfTheWallsIsLeftAsItIs) {
  const WallClearance c = Make({Building()});
  const std::vector<Vec2> way = Line({-5.0, -2.0}, {25.0, -2.0});
  for (const Vec2& p : c.Apply(way)) EXPECT_NEAR(p.y(), -2.0, 1e-9);
}

TEST(WallClearanceTest, APassageNarrowerThanTwiceTheClearanceIsNotMadeWorse) {
  // Two buildings 1.2 m apart, the way down the middle: moving off one wall would take the
  // route to 0.4 m of the other; it stays in the middle.
  const WallClearance c = Make({Building(0.0, 0.6), Building(0.0, -10.6)});
  const std::vector<Vec2> way = Line({-5.0, 0.0}, {25.0, 0.0});
  for (const Vec2& p : c.Apply(way)) EXPECT_NEAR(p.y(), 0.0, 1e-9) << p.transpose();
}

TEST(WallClearanceTest, ThePointsNearTheEndsDoNotMove) {
  // A delivery to a door on the facade: the way ends on the wall, and stays ending there.
  const WallClearance c = Make({Building()});
  const std::vector<Vec2> way = {{-5.0, -0.2}, {10.0, -0.2}, {10.0, 0.0}};
  const std::vector<Vec2> out = c.Apply(way);
  EXPECT_NEAR((out.back() - Vec2(10.0, 0.0)).norm(), 0.0, 1e-9);
}

TEST(WallClearanceTest, BadOptionsAndNoWalls) {
  WallClearance::Options o;
  o.clearance_m = 0.0;
  EXPECT_FALSE(WallClearance::Create({Building()}, o).ok());
  o = {};
  o.step_m = 0.0;
  EXPECT_FALSE(WallClearance::Create({Building()}, o).ok());
  const WallClearance none = Make({});
  EXPECT_TRUE(std::isinf(none.SignedDistance({0.0, 0.0})));
  const std::vector<Vec2> way = Line({0.0, 0.0}, {10.0, 0.0});
  EXPECT_EQ(none.Apply(way).size(), 21u);  // densified, not moved
  EXPECT_EQ(none.Apply({}).size(), 0u);
}

}  // namespace
}  // namespace autopilot::mapping
