#include "autopilot/planning/arc_check.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace autopilot::planning {
namespace {

using mapping::Costmap2d;

// 10 m x 10 m at 5 cm centred on the origin, every cell `fill`.
Costmap2d Grid(std::uint8_t fill = Costmap2d::kFree) {
  Costmap2d g;
  g.width = 200;
  g.height = 200;
  g.resolution_m = 0.05;
  g.origin_x_m = -5.0;
  g.origin_y_m = -5.0;
  g.cells.assign(200U * 200U, fill);
  return g;
}

void Box(Costmap2d* g, double x0, double y0, double x1, double y1, std::uint8_t cost) {
  for (int row = 0; row < g->height; ++row) {
    for (int col = 0; col < g->width; ++col) {
      const double x = g->CellCentreX(col), y = g->CellCentreY(row);
      if (x >= x0 && x <= x1 && y >= y0 && y <= y1)
        g->cells[static_cast<std::size_t>(row * g->width + col)] = cost;
    }
  }
}

constexpr double kCell = 0.05;
const ChassisFootprint kCar{};  // 0.095 behind the axle, 0.355 ahead, 0.17 half width

TEST(ArcCheckTest, StraightAheadStopsAtTheWallLessTheFront) {
  Costmap2d g = Grid();
  Box(&g, 3.0, -5.0, 3.2, 5.0, Costmap2d::kLethal);
  const double d = ArcFreeDistance(g, {0.0, 0.0, 0.0}, 0.0, 5.0, true);
  EXPECT_NEAR(d, 3.0 - kCar.front_m, 2 * kCell);
  // Backwards: the rear edge meets a wall behind.
  Costmap2d h = Grid();
  Box(&h, -2.2, -5.0, -2.0, 5.0, Costmap2d::kLethal);
  EXPECT_NEAR(ArcFreeDistance(h, {0.0, 0.0, 0.0}, 0.0, 5.0, false), 2.0 - kCar.rear_m, 2 * kCell);
  EXPECT_DOUBLE_EQ(ArcFreeDistance(h, {0.0, 0.0, 0.0}, 0.0, 1.0, true), 1.0);  // free ahead
}

TEST(ArcCheckTest, TheTurningArcMissesWhatIsStraightAheadAndMeetsWhatIsOnTheCircle) {
  Costmap2d g = Grid();
  Box(&g, 1.8, -0.3, 2.2, 0.3, Costmap2d::kLethal);  // straight ahead, 1.8 m
  EXPECT_NEAR(ArcFreeDistance(g, {0.0, 0.0, 0.0}, 0.0, 3.0, true), 1.8 - kCar.front_m, 2 * kCell);
  // Full left lock (radius 1 m about (0, 1)): the car turns away from it.
  EXPECT_DOUBLE_EQ(ArcFreeDistance(g, {0.0, 0.0, 0.0}, 1.0, 3.0, true), 3.0);
  // A box on that circle at 90 degrees, (1, 1): met before a quarter turn (pi/2 m).
  Costmap2d h = Grid();
  Box(&h, 0.9, 0.9, 1.1, 1.1, Costmap2d::kLethal);
  const double d = ArcFreeDistance(h, {0.0, 0.0, 0.0}, 1.0, 3.0, true);
  EXPECT_GT(d, 0.5);
  EXPECT_LT(d, M_PI / 2);
}

TEST(ArcCheckTest, InflationCountsUnderTheCentrelineOnlyAndUnknownIsFree) {
  Costmap2d g = Grid();
  // An inscribed band beside the car's path (its outline passes over it, its centreline not).
  Box(&g, -1.0, 0.12, 4.0, 0.2, Costmap2d::kInscribed);
  EXPECT_DOUBLE_EQ(ArcFreeDistance(g, {0.0, 0.0, 0.0}, 0.0, 3.0, true), 3.0);
  // The same band across the path stops it.
  Box(&g, 2.0, -1.0, 2.1, 1.0, Costmap2d::kInscribed);
  EXPECT_NEAR(ArcFreeDistance(g, {0.0, 0.0, 0.0}, 0.0, 3.0, true),
              2.0 - (kCar.front_m - kCar.half_width_m), 2 * kCell);
  const Costmap2d unknown = Grid(Costmap2d::kUnknown);
  EXPECT_DOUBLE_EQ(ArcFreeDistance(unknown, {0.0, 0.0, 0.0}, 0.5, 2.0, true), 2.0);
  // Off the grid entirely.
  EXPECT_DOUBLE_EQ(ArcFreeDistance(unknown, {100.0, 0.0, 0.0}, 0.0, 2.0, true), 2.0);
}

TEST(ArcCheckTest, AlreadyTouchingMayMoveAwayNotFurtherIn) {
  Costmap2d g = Grid();
  Box(&g, 0.3, -0.1, 0.6, 0.1, Costmap2d::kLethal);  // against the front bumper
  // Forward only until more of the car meets it (the bonnet's centreline, ~0.1 m on).
  EXPECT_LT(ArcFreeDistance(g, {0.0, 0.0, 0.0}, 0.0, 2.0, true), 0.2);
  EXPECT_DOUBLE_EQ(ArcFreeDistance(g, {0.0, 0.0, 0.0}, 0.0, 1.0, false), 1.0);
  // Backing away, then meeting a wall behind: blocked there.
  Box(&g, -1.5, -5.0, -1.4, 5.0, Costmap2d::kLethal);
  EXPECT_NEAR(ArcFreeDistance(g, {0.0, 0.0, 0.0}, 0.0, 2.0, false), 1.4 - kCar.rear_m, 2 * kCell);
}

// The nearest lethal cell ahead of the front edge, a band either side of the car's way; what is
// beside the car (behind its front) or outside the band does not count.
TEST(ArcCheckTest, ForwardClearanceMeasuresFromTheFrontWithinTheBand) {
  Costmap2d g = Grid();
  Box(&g, 1.5, 0.55, 1.6, 0.65, Costmap2d::kLethal);    // ahead, 0.38-0.48 m beside the car
  Box(&g, 0.0, -0.45, 0.2, -0.35, Costmap2d::kLethal);  // beside the car, behind its front
  Box(&g, 1.0, 1.5, 1.1, 1.6, Costmap2d::kLethal);      // outside the 0.6 m band
  const double ahead_x = 1.5 + 0.5 * kCell - kCar.front_m;
  const double beside_y = 0.55 + 0.5 * kCell - kCar.half_width_m;
  EXPECT_NEAR(ForwardClearance(g, {0.0, 0.0, 0.0}, 0.6, 3.0), std::hypot(ahead_x, beside_y), kCell);
  // Turned round, none of them is ahead: the full range.
  EXPECT_DOUBLE_EQ(ForwardClearance(g, {0.0, 0.0, M_PI}, 0.6, 3.0), 3.0);
  // Points in base_link: straight ahead and a step to the side.
  EXPECT_NEAR(ForwardClearance({{2.0, 0.0}, {-1.0, 0.0}}, 0.6, 3.0), 2.0 - kCar.front_m, 1e-12);
  EXPECT_NEAR(ForwardClearance({{1.0, -0.67}}, 0.6, 3.0),
              std::hypot(1.0 - kCar.front_m, 0.67 - kCar.half_width_m), 1e-12);
  EXPECT_DOUBLE_EQ(ForwardClearance({{1.0, -0.8}}, 0.6, 3.0), 3.0);
  EXPECT_DOUBLE_EQ(ForwardClearance(g, {NAN, 0.0, 0.0}, 0.6, 3.0), 0.0);
}

TEST(ArcCheckTest, NonFiniteOrNoDistanceGivesZero) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_DOUBLE_EQ(ArcFreeDistance(Grid(), {nan, 0.0, 0.0}, 0.0, 2.0, true), 0.0);
  EXPECT_DOUBLE_EQ(ArcFreeDistance(Grid(), {0.0, 0.0, 0.0}, nan, 2.0, true), 0.0);
  EXPECT_DOUBLE_EQ(ArcFreeDistance(Grid(), {0.0, 0.0, 0.0}, 0.0, 0.0, true), 0.0);
}

}  // namespace
}  // namespace autopilot::planning
