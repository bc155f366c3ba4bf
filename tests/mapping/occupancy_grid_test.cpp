#include "autopilot/mapping/occupancy_grid.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "../estimation/synthetic_world.hpp"

namespace autopilot::mapping {
namespace {

constexpr double kPi = 3.14159265358979323846;

using Wall = estimation::testing::Segment;

// A 12 m x 8 m room with a 2 m x 1 m box, in map coordinates.
std::vector<Wall> Room() {
  std::vector<Wall> w;
  estimation::testing::AddBox(w, 0, 0, 12, 8);
  estimation::testing::AddBox(w, 7, 3, 9, 4);
  return w;
}

double Cast(const std::vector<Wall>& walls, const Eigen::Vector2d& o, double a) {
  return estimation::testing::RayCast(walls, o, a);
}

double DistanceToWalls(const std::vector<Wall>& walls, const Eigen::Vector2d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Wall& s : walls) {
    const Eigen::Vector2d e = s.b - s.a;
    const double u = std::clamp((p - s.a).dot(e) / e.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (s.a + u * e - p).norm());
  }
  return best;
}

// 40 scans of 361 beams (1 cm noise) along a path through the room, at their true poses.
void Drive(std::vector<Eigen::Vector3d>& poses, std::vector<std::vector<Eigen::Vector2d>>& scans) {
  const std::vector<Wall> walls = Room();
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (int k = 0; k < 40; ++k) {
    const Eigen::Vector3d pose(2.0 + 0.2 * k, 1.5 + 0.1 * k, 0.3 * std::sin(0.2 * k));
    std::vector<Eigen::Vector2d> scan;
    for (int i = 0; i < 361; ++i) {
      const double a = -kPi + 2.0 * kPi * i / 361.0;
      const double r = Cast(walls, pose.head<2>(), pose.z() + a);
      if (!(r < 30.0)) continue;
      const double rn = r + noise(rng);
      scan.emplace_back(rn * std::cos(a), rn * std::sin(a));
    }
    poses.push_back(pose);
    scans.push_back(scan);
  }
}

TEST(OccupancyGrid, WallsLandOnTheWallsAndTheRoomIsFree) {
  std::vector<Eigen::Vector3d> poses;
  std::vector<std::vector<Eigen::Vector2d>> scans;
  Drive(poses, scans);
  auto grid = OccupancyGrid::Build(poses, scans, {});
  ASSERT_TRUE(grid.ok()) << grid.status().ToString();
  const std::vector<Wall> walls = Room();
  std::vector<double> d;
  for (const Eigen::Vector2d& c : grid->OccupiedCentres()) d.push_back(DistanceToWalls(walls, c));
  ASSERT_GT(d.size(), 500u);
  std::sort(d.begin(), d.end());
  const double median = d[d.size() / 2], p95 = d[d.size() * 95 / 100];
  std::printf("occupied cells: %zu, distance to the walls: median %.3f m, p95 %.3f m\n", d.size(),
              median, p95);
  EXPECT_LT(median, 0.05);
  EXPECT_LT(p95, 0.1);
  // Inside the room is free, the box's inside and the outside unknown.
  auto cell = [&](double x, double y) {
    const Eigen::Vector2d c = (Eigen::Vector2d(x, y) - grid->origin()) / grid->resolution_m();
    return grid->At(static_cast<int>(std::floor(c.x())), static_cast<int>(std::floor(c.y())));
  };
  EXPECT_EQ(cell(4.0, 4.0), OccupancyGrid::Cell::kFree);
  EXPECT_EQ(cell(10.5, 6.5), OccupancyGrid::Cell::kFree);
  EXPECT_EQ(cell(8.0, 3.5), OccupancyGrid::Cell::kUnknown);
  EXPECT_EQ(cell(-0.5, 4.0), OccupancyGrid::Cell::kUnknown);
  EXPECT_EQ(cell(6.0, 0.0), OccupancyGrid::Cell::kOccupied);
}

TEST(OccupancyGrid, WritesTheMapServerLayout) {
  std::vector<Eigen::Vector3d> poses;
  std::vector<std::vector<Eigen::Vector2d>> scans;
  Drive(poses, scans);
  OccupancyGrid::Options o;
  o.resolution_m = 0.1;
  auto grid = OccupancyGrid::Build(poses, scans, o);
  ASSERT_TRUE(grid.ok());
  const std::string dir = ::testing::TempDir() + "grid_write";
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(grid->Write(dir).ok());
  const cv::Mat image = cv::imread(dir + "/map.pgm", cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, grid->width());
  EXPECT_EQ(image.rows, grid->height());
  // The first row is the top: the cell at (4, 4) m is free (254), the corner unknown (205).
  const int col = static_cast<int>((4.0 - grid->origin().x()) / 0.1);
  const int row = grid->height() - 1 - static_cast<int>((4.0 - grid->origin().y()) / 0.1);
  EXPECT_EQ(image.at<std::uint8_t>(row, col), 254);
  EXPECT_EQ(image.at<std::uint8_t>(0, 0), 205);
  std::ifstream yaml(dir + "/map.yaml");
  std::stringstream text;
  text << yaml.rdbuf();
  EXPECT_NE(text.str().find("image: map.pgm"), std::string::npos) << text.str();
  EXPECT_NE(text.str().find("resolution: 0.100000"), std::string::npos) << text.str();
  char origin[96];
  std::snprintf(origin, sizeof origin, "origin: [%.6f, %.6f, 0.0]", grid->origin().x(),
                grid->origin().y());
  EXPECT_NE(text.str().find(origin), std::string::npos) << text.str();
  EXPECT_NE(text.str().find("occupied_thresh: 0.650"), std::string::npos);
}

TEST(OccupancyGrid, ReadsBackWhatItWrote) {
  std::vector<Eigen::Vector3d> poses;
  std::vector<std::vector<Eigen::Vector2d>> scans;
  Drive(poses, scans);
  auto grid = OccupancyGrid::Build(poses, scans, {});
  ASSERT_TRUE(grid.ok());
  const std::string dir = ::testing::TempDir() + "grid_read";
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(grid->Write(dir).ok());
  auto back = OccupancyGrid::Read(dir + "/map.yaml");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->width(), grid->width());
  ASSERT_EQ(back->height(), grid->height());
  EXPECT_NEAR(back->resolution_m(), grid->resolution_m(), 1e-9);
  EXPECT_NEAR((back->origin() - grid->origin()).norm(), 0.0, 1e-5);
  int differ = 0;
  for (int iy = 0; iy < grid->height(); ++iy) {
    for (int ix = 0; ix < grid->width(); ++ix) differ += back->At(ix, iy) != grid->At(ix, iy);
  }
  EXPECT_EQ(differ, 0);
  EXPECT_EQ(back->OccupiedCentres().size(), grid->OccupiedCentres().size());
}

// map_server's other spellings: scale mode, negate, an image elsewhere, thresholds of its own.
TEST(OccupancyGrid, ReadsMapServerYamlAsMapServerDoes) {
  const std::string dir = ::testing::TempDir() + "grid_read_ms";
  std::filesystem::create_directories(dir + "/img");
  cv::Mat image(2, 3, CV_8UC1);
  // Top row: 0 (black), 128, 255 (white); bottom row: 30, 200, 250.
  const std::uint8_t values[6] = {0, 128, 255, 30, 200, 250};
  for (int k = 0; k < 6; ++k) image.at<std::uint8_t>(k / 3, k % 3) = values[k];
  ASSERT_TRUE(cv::imwrite(dir + "/img/m.png", image));
  {
    std::ofstream y(dir + "/m.yaml");
    y << "image: img/m.png\nresolution: 0.5\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\n"
         "occupied_thresh: 0.6\nfree_thresh: 0.3\nmode: scale\n";
  }
  auto g = OccupancyGrid::Read(dir + "/m.yaml");
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  using C = OccupancyGrid::Cell;
  // Row 0 of the image is iy = 1. p = (255 - v) / 255.
  EXPECT_EQ(g->At(0, 1), C::kOccupied);  // p 1.0
  EXPECT_EQ(g->At(1, 1), C::kUnknown);   // p 0.50
  EXPECT_EQ(g->At(2, 1), C::kFree);      // p 0.0
  EXPECT_EQ(g->At(0, 0), C::kOccupied);  // p 0.88
  EXPECT_EQ(g->At(1, 0), C::kFree);      // p 0.22
  EXPECT_EQ(g->At(2, 0), C::kFree);
  ASSERT_EQ(g->OccupiedCentres().size(), 2u);
  EXPECT_NEAR(g->OccupiedCentres()[0].x(), -0.75, 1e-9);  // cell (0, 0)'s centre
  EXPECT_NEAR(g->OccupiedCentres()[0].y(), 2.25, 1e-9);
  {
    std::ofstream y(dir + "/n.yaml");
    y << "image: " << dir << "/img/m.png\nresolution: 0.5\norigin: [0, 0, 0]\nnegate: 1\n";
  }
  auto n = OccupancyGrid::Read(dir + "/n.yaml");  // absolute image path, default thresholds
  ASSERT_TRUE(n.ok()) << n.status().ToString();
  EXPECT_EQ(n->At(0, 1), C::kFree);      // p 0.0 negated
  EXPECT_EQ(n->At(2, 1), C::kOccupied);  // p 1.0
}

TEST(OccupancyGrid, ReadRefusesMalformedMapsByName) {
  const std::string dir = ::testing::TempDir() + "grid_read_bad";
  std::filesystem::create_directories(dir);
  cv::Mat image(2, 2, CV_8UC1, cv::Scalar(0));
  ASSERT_TRUE(cv::imwrite(dir + "/m.pgm", image));
  const auto read = [&](const std::string& text) {
    {
      std::ofstream y(dir + "/bad.yaml");
      y << text;
    }
    return OccupancyGrid::Read(dir + "/bad.yaml").status();
  };
  EXPECT_EQ(OccupancyGrid::Read(dir + "/none.yaml").status().code(), core::StatusCode::kNotFound);
  const std::string ok = "image: m.pgm\nresolution: 0.05\n";
  const struct {
    std::string text, says;
  } cases[] = {
      {"image: [m.pgm\n", "not YAML"},
      {"just text\n", "no keys"},
      {"image: m.pgm\nresolution: 0.05\n", "needs image, resolution and origin"},
      {ok + "origin: [0, 0]\n", "origin must be"},
      {ok + "origin: [0, 0, 0.5]\n", "yaw must be 0"},
      {ok + "origin: [a, 0, 0]\n", "wrong type"},
      {ok + "origin: [0, 0, 0]\nmode: raw\n", "mode must be"},
      {ok + "origin: [0, 0, 0]\nnegate: 2\n", "negate must be"},
      {ok + "origin: [0, 0, 0]\nfree_thresh: 0.9\n", "free_thresh"},
      {"image: m.pgm\nresolution: 0\norigin: [0, 0, 0]\n", "resolution_m"},
      {"image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "cannot read its image"},
  };
  for (const auto& c : cases) {
    const core::Status st = read(c.text);
    EXPECT_EQ(st.code(), core::StatusCode::kInvalidArgument) << c.text;
    EXPECT_NE(st.message().find(c.says), std::string::npos) << c.text << " -> " << st.message();
    EXPECT_NE(st.message().find("bad.yaml"), std::string::npos) << st.message();
  }
}

TEST(OccupancyGrid, RefusesBadInput) {
  EXPECT_FALSE(OccupancyGrid::Build({}, {}, {}).ok());  // Nothing to draw.
  EXPECT_FALSE(OccupancyGrid::Build({{0, 0, 0}}, {}, {}).ok());  // Counts differ.
  OccupancyGrid::Options o;
  o.resolution_m = 0.0;
  EXPECT_FALSE(OccupancyGrid::Build({{0, 0, 0}}, {{{1, 0}}}, o).ok());
  o = {};
  o.max_cells = 10;
  EXPECT_FALSE(OccupancyGrid::Build({{0, 0, 0}}, {{{5, 0}}}, o).ok());
  // Non-finite poses and points are skipped, not drawn.
  const double nan = std::nan("");
  auto grid = OccupancyGrid::Build({{nan, 0, 0}, {0, 0, 0}}, {{{1, 0}}, {{2, 0}, {nan, 1}}}, {});
  ASSERT_TRUE(grid.ok());
  EXPECT_EQ(grid->OccupiedCentres().size(), 1u);
}

}  // namespace
}  // namespace autopilot::mapping
