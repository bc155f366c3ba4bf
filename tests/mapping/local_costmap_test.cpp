#include "autopilot/mapping/local_costmap.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

#include "autopilot/mapping/costmap_message.hpp"

namespace autopilot::mapping {
namespace {

constexpr double kRes = 0.05;
// Sensor at a voxel centre, scan plane inside one voxel layer.
const SensorPose2d kPose{0.025, 0.025, 0.0, 0.22};

// A 360 deg scan at 0.5 deg steps (YDLIDAR X4-like); range_of(angle) returns 0 for no return.
LidarScan MakeScan(const std::function<float(double)>& range_of) {
  LidarScan scan;
  for (int i = 0; i < 720; ++i) {
    const double a = -std::numbers::pi + i * std::numbers::pi / 360.0;
    scan.angles_rad.push_back(static_cast<float>(a));
    scan.ranges_m.push_back(range_of(a));
  }
  return scan;
}

// Range from `from` (sensor yaw 0) to the segment x = wall_x, |y - from.y| <= half_width.
float WallRange(double a, double wall_x, double half_width, const SensorPose2d& from = kPose) {
  if (std::cos(a) <= 0.0) return 0.0F;
  const double dx = wall_x - from.x_m;
  const double dy = dx * std::tan(a);
  if (std::abs(dy) > half_width) return 0.0F;
  return static_cast<float>(std::hypot(dx, dy));
}

LocalCostmap MakeCostmap(const LocalCostmap::Options& options = {}) {
  auto costmap = LocalCostmap::Create(options);
  EXPECT_TRUE(costmap.ok()) << costmap.status().ToString();
  return std::move(costmap).value();
}

TEST(LocalCostmapTest, WindowIsSizedAndAlignedOnVoxels) {
  LocalCostmap costmap = MakeCostmap();
  const Costmap2d grid = costmap.Project(0);
  EXPECT_EQ(grid.width, 400);  // 20 m at 5 cm
  EXPECT_EQ(grid.height, 400);
  EXPECT_DOUBLE_EQ(grid.resolution_m, kRes);
  EXPECT_NEAR(grid.origin_x_m, -10.0, 1e-9);
  EXPECT_NEAR(grid.origin_y_m, -10.0, 1e-9);
  for (std::uint8_t c : grid.cells) ASSERT_EQ(c, Costmap2d::kUnknown);
}

TEST(LocalCostmapTest, WallIsLethalRayIsFreeShadowIsUnknown) {
  LocalCostmap costmap = MakeCostmap();
  const double wall_x = 3.025;
  ASSERT_TRUE(
      costmap.InsertScan(MakeScan([&](double a) { return WallRange(a, wall_x, 2.0); }), kPose)
          .ok());
  const Costmap2d grid = costmap.Project(0);
  for (double y = -1.95; y <= 1.95; y += kRes) {
    EXPECT_EQ(grid.At(wall_x, y), Costmap2d::kLethal) << "y=" << y;
  }
  // The approach to the wall is free up to the inflation (0.6 m), inflated nearer.
  EXPECT_EQ(grid.At(1.0, 0.0), Costmap2d::kFree);
  EXPECT_EQ(grid.At(2.3, 0.0), Costmap2d::kFree);
  EXPECT_EQ(grid.At(2.925, 0.0), Costmap2d::kInscribed);
  EXPECT_GT(grid.At(2.725, 0.0), 0);
  EXPECT_LT(grid.At(2.725, 0.0), Costmap2d::kInscribed);
  // Shadow: behind the wall, nothing seen.
  EXPECT_EQ(grid.At(4.0, 0.0), Costmap2d::kUnknown);
}

// Inserts a ghost once, then scans that see through it; how many it takes to clear it.
int ScansToClearGhost(double prob_miss) {
  LocalCostmap::Options options;
  options.prob_miss = prob_miss;
  LocalCostmap costmap = MakeCostmap(options);
  const double ghost_x = 2.025;
  const double far_wall_x = 4.025;
  const LidarScan ghost_scan = MakeScan([&](double a) {
    const float ghost = WallRange(a, ghost_x, 0.3);
    return ghost > 0.0F ? ghost : WallRange(a, far_wall_x, 2.0);
  });
  const LidarScan clear_scan = MakeScan([&](double a) { return WallRange(a, far_wall_x, 2.0); });
  EXPECT_TRUE(costmap.InsertScan(ghost_scan, kPose).ok());
  const int ghost_cells = 11;  // y = -0.25 ... 0.25
  auto ghost_cells_with = [&](std::uint8_t cost) {
    const Costmap2d grid = costmap.Project(0);
    int n = 0;
    for (double y = -0.25; y <= 0.25 + 1e-9; y += kRes) n += grid.At(ghost_x, y) == cost ? 1 : 0;
    return n;
  };
  EXPECT_EQ(ghost_cells_with(Costmap2d::kLethal), ghost_cells);
  for (int scan = 1; scan <= 10; ++scan) {
    EXPECT_TRUE(costmap.InsertScan(clear_scan, kPose).ok());
    if (ghost_cells_with(Costmap2d::kLethal) == 0) {
      // Cleared for good: free, and the far wall is still there.
      const Costmap2d grid = costmap.Project(0);
      EXPECT_EQ(grid.At(ghost_x, 0.0), Costmap2d::kFree);
      EXPECT_EQ(grid.At(far_wall_x, 0.0), Costmap2d::kLethal);
      return scan;
    }
    EXPECT_EQ(ghost_cells_with(Costmap2d::kLethal), ghost_cells) << "clears all at once";
  }
  return -1;
}

TEST(LocalCostmapTest, GhostObstacleClearsOnceSeenFree) {
  // One hit adds l(0.7) = 0.847; each miss l(0.4) = -0.405: the third miss clears it; with
  // l(0.2) = -1.386 the first does.
  EXPECT_EQ(ScansToClearGhost(0.4), 3);
  EXPECT_EQ(ScansToClearGhost(0.2), 1);
}

TEST(LocalCostmapTest, NoReturnClearsUpToItsLimitAndMarksNothing) {
  LocalCostmap costmap = MakeCostmap();  // no_return_clear_range_m = 4
  ASSERT_TRUE(costmap.InsertScan(MakeScan([](double) { return 0.0F; }), kPose).ok());
  const Costmap2d grid = costmap.Project(0);
  EXPECT_EQ(grid.At(kPose.x_m + 3.9, kPose.y_m), Costmap2d::kFree);
  EXPECT_EQ(grid.At(kPose.x_m, kPose.y_m - 3.9), Costmap2d::kFree);
  EXPECT_EQ(grid.At(kPose.x_m + 4.2, kPose.y_m), Costmap2d::kUnknown);
  int lethal = 0;
  for (std::uint8_t c : grid.cells) lethal += c >= Costmap2d::kInscribed && c != 255 ? 1 : 0;
  EXPECT_EQ(lethal, 0);

  // Returns beyond max_range_m (10 m) are no-returns too; infinities and NaNs as well.
  LocalCostmap far = MakeCostmap();
  ASSERT_TRUE(far.InsertScan(MakeScan([](double) { return 12.0F; }), kPose).ok());
  LidarScan odd = MakeScan([](double) { return std::numeric_limits<float>::infinity(); });
  odd.ranges_m[0] = std::nanf("");
  ASSERT_TRUE(far.InsertScan(odd, kPose).ok());
  for (std::uint8_t c : far.Project(0).cells) ASSERT_NE(c, Costmap2d::kLethal);

  // Clearing off: no-returns leave the map empty.
  LocalCostmap::Options off;
  off.no_return_clear_range_m = 0.0;
  LocalCostmap dark = MakeCostmap(off);
  ASSERT_TRUE(dark.InsertScan(MakeScan([](double) { return 0.0F; }), kPose).ok());
  EXPECT_EQ(dark.NumLeafNodes(), 0U);
}

TEST(LocalCostmapTest, RecentringKeepsCellsInTheMapFrameAndDropsWhatLeaves) {
  LocalCostmap costmap = MakeCostmap();
  const double wall_x = 3.025;
  ASSERT_TRUE(
      costmap.InsertScan(MakeScan([&](double a) { return WallRange(a, wall_x, 1.0); }), kPose)
          .ok());
  const std::size_t leaves = costmap.NumLeafNodes();
  // Within the recentre distance (1 m) the window stays.
  EXPECT_FALSE(costmap.Follow(0.9, -0.9));
  // 6.3 m east: the window moves and the wall keeps its map position.
  ASSERT_TRUE(costmap.Follow(6.3, 0.0));
  Costmap2d grid = costmap.Project(0);
  EXPECT_NEAR(grid.origin_x_m, 6.3 - 10.0, kRes);
  EXPECT_NEAR(std::remainder(grid.origin_x_m, kRes), 0.0, 1e-9);
  EXPECT_EQ(grid.At(wall_x, 0.0), Costmap2d::kLethal);
  EXPECT_EQ(grid.At(wall_x, 0.9), Costmap2d::kLethal);
  EXPECT_EQ(grid.At(1.5, 0.0), Costmap2d::kFree);
  // The part of the scan west of the new window edge (x < -3.7) is gone.
  EXPECT_LT(costmap.NumLeafNodes(), leaves);
  // 30 m east: the wall leaves the window; coming back finds nothing there.
  ASSERT_TRUE(costmap.Follow(30.0, 0.0));
  EXPECT_EQ(costmap.NumLeafNodes(), 0U);
  ASSERT_TRUE(costmap.Follow(0.0, 0.0));
  grid = costmap.Project(0);
  EXPECT_EQ(grid.At(wall_x, 0.0), Costmap2d::kUnknown);
  // Non-finite positions are ignored.
  EXPECT_FALSE(costmap.Follow(std::nan(""), 0.0));
}

TEST(LocalCostmapTest, RaysStopAtTheWindowEdge) {
  LocalCostmap::Options options;
  options.window_size_m = 4.0;
  options.recenter_distance_m = 0.5;
  LocalCostmap costmap = MakeCostmap(options);
  // Returns at 8 m, well outside the 4 m window: the window's cells are cleared, nothing more.
  ASSERT_TRUE(costmap.InsertScan(MakeScan([](double) { return 8.0F; }), kPose).ok());
  const Costmap2d grid = costmap.Project(0);
  EXPECT_EQ(grid.At(1.9, 0.0), Costmap2d::kFree);
  for (std::uint8_t c : grid.cells) ASSERT_NE(c, Costmap2d::kLethal);
  EXPECT_LE(costmap.NumLeafNodes(), static_cast<std::size_t>(80 * 80));
}

// Costs of the ROS inflation layer at distance d from the obstacle cell (inscribed 0.17 m,
// inflation 0.6 m, scaling 10 / m): 253 within 0.17 m, round(252 exp(-10 (d - 0.17))) to 0.6 m.
TEST(LocalCostmapTest, InflationCostsAtKnownDistances) {
  LocalCostmap costmap = MakeCostmap();
  ASSERT_TRUE(costmap.InsertScan(MakeScan([](double) { return 0.0F; }), kPose).ok());
  // One obstacle point at the cell centre (1.025, 0.025), inside the cleared disc.
  costmap.AddObstaclePoints({Eigen::Vector2d(1.025, 0.025)}, 1'000'000);
  const Costmap2d grid = costmap.Project(1'000'000);
  const auto at = [&](double dx, double dy) {
    return static_cast<int>(grid.At(1.025 + dx, 0.025 + dy));
  };
  EXPECT_EQ(at(0.0, 0.0), 254);
  EXPECT_EQ(at(0.10, 0.0), 253);
  EXPECT_EQ(at(0.0, -0.15), 253);
  EXPECT_EQ(at(0.10, 0.10), 253);  // d = 0.141
  EXPECT_EQ(at(0.20, 0.0), 187);   // 252 exp(-0.3) = 186.7
  EXPECT_EQ(at(0.0, 0.30), 69);    // 252 exp(-1.3) = 68.7
  EXPECT_EQ(at(-0.30, -0.40), 9);  // d = 0.5: 252 exp(-3.3) = 9.29
  EXPECT_EQ(at(0.55, 0.0), 6);     // 252 exp(-3.8) = 5.64
  EXPECT_EQ(at(0.65, 0.0), 0);     // beyond the inflation radius
  EXPECT_EQ(at(0.0, 1.5), 0);
  // Far from it the unknown stays unknown (outside the 4 m cleared disc).
  EXPECT_EQ(grid.At(4.5, 0.0), Costmap2d::kUnknown);

  // The point ages out after obstacle_max_age_s (1 s).
  const Costmap2d later = costmap.Project(2'100'000);
  EXPECT_EQ(later.At(1.025, 0.025), Costmap2d::kFree);
  costmap.AddObstaclePoints({}, 2'100'000);
  EXPECT_EQ(costmap.NumObstaclePoints(), 0U);
}

TEST(LocalCostmapTest, UnknownCellsAreInflatedOnlyWithinTheInscribedRadius) {
  LocalCostmap costmap = MakeCostmap();
  costmap.AddObstaclePoints({Eigen::Vector2d(5.025, 5.025)}, 0);  // nothing seen around it
  const Costmap2d grid = costmap.Project(0);
  EXPECT_EQ(grid.At(5.025, 5.025), Costmap2d::kLethal);
  EXPECT_EQ(grid.At(5.125, 5.025), Costmap2d::kInscribed);
  EXPECT_EQ(grid.At(5.325, 5.025), Costmap2d::kUnknown);
}

TEST(LocalCostmapTest, IrReadingAppearsAsAnObstacleAndClearsWhenFree) {
  LocalCostmap costmap = MakeCostmap();
  // Robot at (2.025, 1.025) facing north (+y); IR at the front bumper 0.30 m ahead, looking
  // forward, reading 0.20 m: an obstacle 0.50 m north of the robot.
  const Pose2d robot{2.025, 1.025, std::numbers::pi / 2.0};
  IrReading ir;
  ir.mount_x_m = 0.30;
  ir.mount_z_m = 0.12;
  ir.range_m = 0.20;
  ASSERT_TRUE(costmap.InsertIr(ir, robot).ok());
  Costmap2d grid = costmap.Project(0);
  EXPECT_EQ(grid.At(2.025, 1.525), Costmap2d::kLethal);
  EXPECT_EQ(grid.At(2.025, 1.425), Costmap2d::kInscribed);  // on the cleared ray, 0.1 m away

  // A reading beyond 0.30 m sees nothing: the ray clears and after enough misses the
  // obstacle goes.
  ir.range_m = 0.8;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(costmap.InsertIr(ir, robot).ok());
  grid = costmap.Project(0);
  EXPECT_EQ(grid.At(2.025, 1.525), Costmap2d::kFree);
  EXPECT_EQ(grid.At(2.025, 1.700), Costmap2d::kUnknown);  // past the IR's reach

  // Below the minimum range the SHARP folds back: ignored.
  ir.range_m = 0.02;
  const std::size_t leaves = costmap.NumLeafNodes();
  ASSERT_TRUE(costmap.InsertIr(ir, robot).ok());
  EXPECT_EQ(costmap.NumLeafNodes(), leaves);
}

TEST(LocalCostmapTest, BadInputIsRefusedAndChangesNothing) {
  LocalCostmap costmap = MakeCostmap();
  LidarScan bad;
  bad.angles_rad = {0.0F, 0.1F};
  bad.ranges_m = {1.0F};
  EXPECT_EQ(costmap.InsertScan(bad, kPose).code(), core::StatusCode::kInvalidArgument);
  SensorPose2d nan_pose = kPose;
  nan_pose.yaw_rad = std::nan("");
  EXPECT_FALSE(costmap.InsertScan(MakeScan([](double) { return 1.0F; }), nan_pose).ok());
  SensorPose2d far_pose = kPose;
  far_pose.x_m = 5000.0;
  EXPECT_FALSE(costmap.InsertScan(MakeScan([](double) { return 1.0F; }), far_pose).ok());
  EXPECT_FALSE(costmap.InsertIr(IrReading{}, Pose2d{0.0, std::nan(""), 0.0}).ok());
  ASSERT_TRUE(costmap.InsertScan({}, kPose).ok());
  costmap.AddObstaclePoints({Eigen::Vector2d(std::nan(""), 0.0), Eigen::Vector2d(50.0, 0.0)}, 0);
  EXPECT_EQ(costmap.NumLeafNodes(), 0U);
  EXPECT_EQ(costmap.NumObstaclePoints(), 0U);
}

TEST(LocalCostmapTest, OptionsValidateNamesTheField) {
  EXPECT_TRUE(LocalCostmap::Options{}.Validate().ok());
  LocalCostmap::Options o;
  o.resolution_m = 0.0;
  EXPECT_NE(o.Validate().message().find("resolution_m"), std::string::npos);
  EXPECT_FALSE(LocalCostmap::Create(o).ok());
  o = {};
  o.inscribed_radius_m = 1.0;
  EXPECT_NE(o.Validate().message().find("inscribed_radius_m"), std::string::npos);
  o = {};
  o.recenter_distance_m = 6.0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.no_return_clear_range_m = 11.0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.ir_max_range_m = 0.01;
  EXPECT_FALSE(o.Validate().ok());
}

TEST(CostmapMessageTest, CopiesGridAndFlagsBrokenOnes) {
  Costmap2d grid;
  grid.width = 3;
  grid.height = 2;
  grid.resolution_m = 0.05;
  grid.origin_x_m = -1.5;
  grid.origin_y_m = 2.25;
  grid.cells = {0, 1, 252, 253, 254, 255};
  autopilot::header_t header{};
  header.sample_time_us = 42;
  header.seq = 7;
  header.valid = true;
  autopilot::costmap_t msg;
  FillCostmapMessage(grid, header, &msg);
  EXPECT_EQ(msg.header.sample_time_us, 42);
  EXPECT_EQ(msg.header.seq, 7);
  EXPECT_TRUE(msg.header.valid);
  EXPECT_EQ(msg.width, 3);
  EXPECT_EQ(msg.height, 2);
  EXPECT_EQ(msg.num_cells, 6);
  EXPECT_FLOAT_EQ(msg.resolution_m, 0.05F);
  EXPECT_DOUBLE_EQ(msg.origin_x_m, -1.5);
  EXPECT_DOUBLE_EQ(msg.origin_y_m, 2.25);
  ASSERT_EQ(msg.cells.size(), 6U);
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(static_cast<std::uint8_t>(msg.cells[i]), grid.cells[i]) << i;
  }
  // It survives the wire.
  std::vector<std::uint8_t> buffer(static_cast<std::size_t>(msg.getEncodedSize()));
  ASSERT_EQ(msg.encode(buffer.data(), 0, static_cast<int>(buffer.size())),
            static_cast<int>(buffer.size()));
  autopilot::costmap_t decoded;
  ASSERT_EQ(decoded.decode(buffer.data(), 0, static_cast<int>(buffer.size())),
            static_cast<int>(buffer.size()));
  EXPECT_EQ(decoded.cells, msg.cells);

  grid.cells.pop_back();
  FillCostmapMessage(grid, header, &msg);
  EXPECT_FALSE(msg.header.valid);
  EXPECT_EQ(msg.num_cells, 0);
  EXPECT_TRUE(msg.cells.empty());
}

}  // namespace
}  // namespace autopilot::mapping
