// The depth camera's pipeline on frames the simulator renders with known obstacles: a kerb
// below the lidar's plane and a box, on open ground; the obstacles come out where they are, the
// ground does not.

#include <gtest/gtest.h>

#include <random>

#include "autopilot/perception/depth_obstacles.hpp"
#include "autopilot/sim/depth_render.hpp"
#include "autopilot/sim/world.hpp"
#include "rendered_camera.hpp"

namespace autopilot {
namespace {

using testing::Box;
using testing::NearBox;

// The robot at the origin facing east: base_link is the map frame.
perception::PinholeCamera Astra() {
  perception::PinholeCamera c;
  c.x_m = 0.2;
  c.z_m = 0.3;
  c.pitch_rad = 0.25;
  return c;
}

sim::DepthImage Render(const sim::World& world, const perception::PinholeCamera& c,
                       std::mt19937_64* rng) {
  return sim::RenderDepth(world, {c.x_m, c.y_m, c.z_m, c.yaw_rad, c.pitch_rad},
                          testing::SimModelOf(c), rng);
}

TEST(DepthPipelineTest, RenderedGroundIsAtTheGroundPlane) {
  const sim::World world = testing::RoadWorldWith({});
  const auto c = Astra();
  const sim::DepthImage img = Render(world, c, nullptr);
  const auto pts = perception::DepthToPoints(c, img.depth_m, 4);
  ASSERT_GT(pts.size(), 5000u);
  for (const auto& p : pts) ASSERT_NEAR(p.z(), 0.0, 1e-4);
  // The bottom rows are nearer than the Astra's 0.6 m: no return there. Row 330 sees the
  // ground where the ground projection of that pixel says.
  EXPECT_EQ(img.depth_m[static_cast<std::size_t>((c.height - 1) * c.width + 320)], 0.0f);
  const auto ground = perception::PixelToGround(c, 320, 330);
  ASSERT_TRUE(ground.has_value());
  const float z = img.depth_m[static_cast<std::size_t>(330 * c.width + 320)];
  ASSERT_GT(z, 0.0f);
  const Eigen::Vector3d seen = c.Origin() + static_cast<double>(z) * c.Ray(320, 330);
  EXPECT_NEAR(seen.x(), ground->x(), 1e-4);
  EXPECT_NEAR(seen.y(), ground->y(), 1e-4);
}

TEST(DepthPipelineTest, AKerbBelowTheLidarAndABoxAreFoundAndTheGroundIsNot) {
  const Box kerb{2.4, -1.5, 2.55, 1.5, 0.12};  // 12 cm: under the lidar's plane
  const Box box{3.8, 0.8, 4.3, 1.3, 1.0};
  const sim::World world = testing::RoadWorldWith({kerb, box});
  const auto c = Astra();
  std::mt19937_64 rng(7);
  const sim::DepthImage img = Render(world, c, &rng);  // with the Astra's range noise
  auto made = perception::DepthObstacles::Create(c, {});
  ASSERT_TRUE(made.ok()) << made.status().ToString();
  const perception::DepthObstacleResult r = made->Detect(img.depth_m);
  EXPECT_TRUE(r.ground_found) << r.note;
  int on_kerb = 0, on_box = 0, elsewhere = 0;
  float kerb_top = 0.0f;
  for (const auto& p : r.obstacle_points_base) {
    if (NearBox(p, kerb, 0.1)) {
      ++on_kerb;
      kerb_top = std::max(kerb_top, p.z());
    } else if (NearBox(p, box, 0.1)) {
      ++on_box;
    } else {
      ++elsewhere;
    }
  }
  std::printf("[ depth    ] %d points: %d on the kerb (top %.3f m), %d on the box, %d elsewhere\n",
              static_cast<int>(r.obstacle_points_base.size()), on_kerb, kerb_top, on_box,
              elsewhere);
  EXPECT_GE(on_kerb, 20);
  EXPECT_GE(on_box, 20);
  EXPECT_EQ(elsewhere, 0);
  EXPECT_LT(kerb_top, 0.17f);
}

TEST(DepthPipelineTest, OpenGroundGivesNoObstaclesAndAWrongSizeSaysSo) {
  const sim::World world = testing::RoadWorldWith({});
  const auto c = Astra();
  std::mt19937_64 rng(8);
  auto made = perception::DepthObstacles::Create(c, {});
  ASSERT_TRUE(made.ok());
  const auto r = made->Detect(Render(world, c, &rng).depth_m);
  EXPECT_TRUE(r.ground_found) << r.note;
  EXPECT_TRUE(r.obstacle_points_base.empty());
  const auto bad = made->Detect(std::vector<float>(10, 1.0f));
  EXPECT_TRUE(bad.obstacle_points_base.empty());
  EXPECT_NE(bad.note.find("size"), std::string::npos);
}

}  // namespace
}  // namespace autopilot
