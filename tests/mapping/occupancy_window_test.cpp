#include "autopilot/mapping/occupancy_window.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <vector>

namespace autopilot::mapping {
namespace {

constexpr double kRes = 0.05;
// Sensor at a voxel centre, scan plane inside one voxel layer (not on a face).
const SensorPose2d kPose{0.025, 0.025, 0.0, 0.22};

// A 360 deg scan at 0.5 deg steps; range_of(angle) returns 0 for no return.
LidarScan MakeScan(const std::function<float(double)>& range_of) {
  LidarScan scan;
  for (int i = 0; i < 720; ++i) {
    const double a = -std::numbers::pi + i * std::numbers::pi / 360.0;
    scan.angles_rad.push_back(static_cast<float>(a));
    scan.ranges_m.push_back(range_of(a));
  }
  return scan;
}

// Range from kPose to the segment x = wall_x, |y - 0.025| <= half_width (no return elsewhere).
float WallRange(double a, double wall_x, double half_width) {
  if (std::cos(a) <= 0.0) return 0.0F;
  const double dx = wall_x - kPose.x_m;
  const double dy = dx * std::tan(a);
  if (std::abs(dy) > half_width) return 0.0F;
  return static_cast<float>(std::hypot(dx, dy));
}

OccupancyWindow MakeWindow() {
  OccupancyWindow::Options options;
  options.resolution_m = kRes;
  auto window = OccupancyWindow::Create(options);
  EXPECT_TRUE(window.ok()) << window.status().ToString();
  return std::move(window).value();
}

TEST(OccupancyWindowTest, WallAheadIsOccupiedSpaceBeforeItFreeBehindItUnknown) {
  OccupancyWindow window = MakeWindow();
  // Wall face in the voxel column x in [3.00, 3.05), from y = -1.975 to 2.025.
  const double wall_x = 3.025;
  ASSERT_TRUE(
      window.InsertScan(MakeScan([&](double a) { return WallRange(a, wall_x, 2.0); }), kPose).ok());
  const OccupancyGrid2d grid = window.ProjectWindow(kPose.x_m, kPose.y_m);
  ASSERT_EQ(grid.width, 200);
  ASSERT_EQ(grid.height, 200);
  ASSERT_EQ(grid.cells.size(), 200U * 200U);

  // Every wall cell is occupied.
  for (double y = -1.95; y <= 1.95; y += kRes) {
    EXPECT_EQ(grid.At(wall_x, y), OccupancyGrid2d::kOccupied) << "y=" << y;
  }
  // Along beams that hit the wall, every cell short of it is free.
  for (double deg = -30.0; deg <= 30.0; deg += 5.0) {
    const double a = deg * std::numbers::pi / 180.0;
    const double r = WallRange(a, wall_x, 2.0);
    for (double d = 0.0; d < r - 2.0 * kRes; d += 0.5 * kRes) {
      EXPECT_EQ(grid.At(kPose.x_m + d * std::cos(a), kPose.y_m + d * std::sin(a)),
                OccupancyGrid2d::kFree)
          << "deg=" << deg << " d=" << d;
    }
  }
  // The wall's shadow is never seen.
  int shadow_cells = 0;
  for (double x = 3.125; x < 4.9; x += kRes) {
    for (double y = -1.475; y < 1.5; y += kRes) {
      ++shadow_cells;
      EXPECT_EQ(grid.At(x, y), OccupancyGrid2d::kUnknown) << x << "," << y;
    }
  }
  EXPECT_GT(shadow_cells, 1000);
  // Beams past the wall's ends return nothing and clear the window out to its edge.
  EXPECT_EQ(grid.At(kPose.x_m, 4.9), OccupancyGrid2d::kFree);
  EXPECT_EQ(grid.At(-4.9, kPose.y_m), OccupancyGrid2d::kFree);
}

TEST(OccupancyWindowTest, NoReturnClearsUpToMaxRangeWithoutMarking) {
  OccupancyWindow window = MakeWindow();
  ASSERT_TRUE(window.InsertScan(MakeScan([](double) { return 0.0F; }), kPose).ok());
  // Window centred 10 m up the y axis: the 90 deg beam ends at max range (10 m) there.
  const OccupancyGrid2d grid = window.ProjectWindow(kPose.x_m, 10.0);
  EXPECT_EQ(grid.At(kPose.x_m, kPose.y_m + 9.9), OccupancyGrid2d::kFree);
  EXPECT_EQ(grid.At(kPose.x_m, kPose.y_m + 10.2), OccupancyGrid2d::kUnknown);
  int occupied = 0;
  for (int8_t c : grid.cells) occupied += c == OccupancyGrid2d::kOccupied ? 1 : 0;
  EXPECT_EQ(occupied, 0);
}

// Inserts a ghost once, then scans that see through it; returns how many it took to clear it.
int ScansToClearGhost(double prob_miss) {
  OccupancyWindow::Options options;
  options.prob_miss = prob_miss;
  auto created = OccupancyWindow::Create(options);
  EXPECT_TRUE(created.ok());
  OccupancyWindow window = std::move(created).value();
  const double ghost_x = 2.025;
  const double far_wall_x = 4.025;
  // One scan sees a 0.6 m wide ghost; later scans see through its place to a far wall.
  const LidarScan ghost_scan = MakeScan([&](double a) {
    const float ghost = WallRange(a, ghost_x, 0.3);
    return ghost > 0.0F ? ghost : WallRange(a, far_wall_x, 2.0);
  });
  const LidarScan clear_scan = MakeScan([&](double a) { return WallRange(a, far_wall_x, 2.0); });
  EXPECT_TRUE(window.InsertScan(ghost_scan, kPose).ok());

  const int ghost_cells = 11;  // y = -0.25 ... 0.25
  auto ghost_cells_in = [&](int8_t state) {
    const OccupancyGrid2d grid = window.ProjectWindow(kPose.x_m, kPose.y_m);
    int n = 0;
    for (double y = -0.25; y <= 0.25 + 1e-9; y += kRes) n += grid.At(ghost_x, y) == state ? 1 : 0;
    return n;
  };
  EXPECT_EQ(ghost_cells_in(OccupancyGrid2d::kOccupied), ghost_cells);
  for (int scan = 1; scan <= 10; ++scan) {
    EXPECT_TRUE(window.InsertScan(clear_scan, kPose).ok());
    const int free = ghost_cells_in(OccupancyGrid2d::kFree);
    if (free == ghost_cells) {
      EXPECT_EQ(window.ProjectWindow(0.0, 0.0).At(far_wall_x, 0.0), OccupancyGrid2d::kOccupied);
      return scan;
    }
    // All ghost voxels got the same updates, so they clear together.
    EXPECT_EQ(free, 0) << "scan " << scan;
  }
  return -1;
}

// One hit adds log-odds l(prob_hit), each miss l(prob_miss); the belief drops below 0.5 on miss
// floor(l(hit) / -l(miss)) + 1.
int ExpectedMissesToClear(double prob_hit, double prob_miss) {
  const auto logodds = [](double p) { return std::log(p / (1.0 - p)); };
  return static_cast<int>(std::floor(logodds(prob_hit) / -logodds(prob_miss))) + 1;
}

TEST(OccupancyWindowTest, GhostObstacleClearsAfterScansSeeThroughIt) {
  const OccupancyWindow::Options defaults;
  // l(0.7) = 0.847, l(0.4) = -0.405: three misses.
  ASSERT_EQ(ExpectedMissesToClear(defaults.prob_hit, defaults.prob_miss), 3);
  EXPECT_EQ(ScansToClearGhost(defaults.prob_miss), 3);
  // l(0.2) = -1.386: one miss.
  ASSERT_EQ(ExpectedMissesToClear(defaults.prob_hit, 0.2), 1);
  EXPECT_EQ(ScansToClearGhost(0.2), 1);
}

TEST(OccupancyWindowTest, ColumnIsOccupiedIfAnyVoxelInTheHeightBandIs) {
  OccupancyWindow window = MakeWindow();
  const auto wall = MakeScan([](double a) { return WallRange(a, 2.025, 2.0); });
  const auto open = MakeScan([](double a) { return WallRange(a, 4.025, 2.0); });
  // The wall at scan height 0.22 m, open space at 0.52 m (e.g. under a table top): occupied.
  ASSERT_TRUE(window.InsertScan(wall, kPose).ok());
  SensorPose2d high = kPose;
  high.z_m = 0.52;
  ASSERT_TRUE(window.InsertScan(open, high).ok());
  const OccupancyGrid2d grid = window.ProjectWindow(0.0, 0.0);
  EXPECT_EQ(grid.At(2.025, 0.0), OccupancyGrid2d::kOccupied);
  EXPECT_EQ(grid.At(3.025, 0.0), OccupancyGrid2d::kFree);
  EXPECT_EQ(grid.At(4.025, 0.0), OccupancyGrid2d::kOccupied);

  // A scan below the band (min_z_m = 0.05) is in the octree but not in the grid.
  OccupancyWindow low_window = MakeWindow();
  SensorPose2d low = kPose;
  low.z_m = 0.02;
  ASSERT_TRUE(low_window.InsertScan(wall, low).ok());
  EXPECT_GT(low_window.NumLeafNodes(), 0U);
  for (int8_t c : low_window.ProjectWindow(0.0, 0.0).cells) ASSERT_EQ(c, OccupancyGrid2d::kUnknown);
}

TEST(OccupancyWindowTest, EmptyScanLeavesMapUnchanged) {
  OccupancyWindow window = MakeWindow();
  ASSERT_TRUE(window.InsertScan({}, kPose).ok());
  EXPECT_EQ(window.NumLeafNodes(), 0U);

  ASSERT_TRUE(
      window.InsertScan(MakeScan([](double a) { return WallRange(a, 3.025, 2.0); }), kPose).ok());
  const std::size_t leaves = window.NumLeafNodes();
  const OccupancyGrid2d before = window.ProjectWindow(0.0, 0.0);
  ASSERT_TRUE(window.InsertScan({}, kPose).ok());
  ASSERT_TRUE(window.InsertEndpoints({}, kPose).ok());
  EXPECT_EQ(window.NumLeafNodes(), leaves);
  EXPECT_EQ(window.ProjectWindow(0.0, 0.0).cells, before.cells);
}

TEST(OccupancyWindowTest, RefusedScanLeavesMapUnchanged) {
  OccupancyWindow window = MakeWindow();
  LidarScan bad;
  bad.angles_rad = {0.0F, 0.1F};
  bad.ranges_m = {1.0F};
  EXPECT_EQ(window.InsertScan(bad, kPose).code(), core::StatusCode::kInvalidArgument);
  SensorPose2d nan_pose = kPose;
  nan_pose.yaw_rad = std::nan("");
  EXPECT_FALSE(window.InsertEndpoints({Eigen::Vector2f(1.0F, 0.0F)}, nan_pose).ok());
  EXPECT_EQ(window.NumLeafNodes(), 0U);
}

TEST(OccupancyWindowTest, EndpointsAreRotatedIntoTheMapFrame) {
  OccupancyWindow window = MakeWindow();
  // Sensor at (1.025, 1.025) facing +y: a return 2 m ahead and 1 m left lands at map
  // (0.025, 3.025).
  const SensorPose2d pose{1.025, 1.025, std::numbers::pi / 2.0, 0.22};
  ASSERT_TRUE(window.InsertEndpoints({Eigen::Vector2f(2.0F, 1.0F)}, pose).ok());
  const OccupancyGrid2d grid = window.ProjectWindow(1.0, 1.0);
  EXPECT_EQ(grid.At(0.025, 3.025), OccupancyGrid2d::kOccupied);
  EXPECT_EQ(grid.At(0.525, 2.025), OccupancyGrid2d::kFree);  // halfway along the ray
  EXPECT_EQ(grid.At(2.025, 3.025), OccupancyGrid2d::kUnknown);
}

TEST(OccupancyWindowTest, WindowIsCentredAndAlignedWithVoxels) {
  OccupancyWindow window = MakeWindow();
  const OccupancyGrid2d grid = window.ProjectWindow(0.31, -0.22);
  EXPECT_EQ(grid.width, 200);
  EXPECT_DOUBLE_EQ(grid.resolution_m, kRes);
  EXPECT_NEAR(grid.origin_x_m, 0.31 - 5.0, 0.5 * kRes + 1e-9);
  EXPECT_NEAR(grid.origin_y_m, -0.22 - 5.0, 0.5 * kRes + 1e-9);
  EXPECT_NEAR(std::remainder(grid.origin_x_m, kRes), 0.0, 1e-9);
  EXPECT_NEAR(std::remainder(grid.origin_y_m, kRes), 0.0, 1e-9);
  for (int8_t c : grid.cells) ASSERT_EQ(c, OccupancyGrid2d::kUnknown);
}

TEST(OccupancyWindowTest, OptionsValidateRejectsNonPositiveResolution) {
  OccupancyWindow::Options options;
  EXPECT_TRUE(options.Validate().ok());
  for (double r : {0.0, -0.05, std::nan("")}) {
    options.resolution_m = r;
    const core::Status status = options.Validate();
    EXPECT_EQ(status.code(), core::StatusCode::kInvalidArgument) << r;
    EXPECT_NE(status.message().find("resolution_m"), std::string::npos) << status.message();
    EXPECT_FALSE(OccupancyWindow::Create(options).ok());
  }
  options = {};
  options.prob_miss = 0.6;
  EXPECT_FALSE(options.Validate().ok());
  options = {};
  options.min_z_m = 3.0;
  EXPECT_FALSE(options.Validate().ok());
}

}  // namespace
}  // namespace autopilot::mapping
