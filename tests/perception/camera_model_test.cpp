#include "autopilot/perception/camera_model.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace autopilot::perception {
namespace {

// The Astra on the robot: 0.2 m ahead of the rear axle, 0.3 m up, pitched 0.25 rad down.
PinholeCamera Astra() {
  PinholeCamera c;
  c.x_m = 0.2;
  c.z_m = 0.3;
  c.pitch_rad = 0.25;
  return c;
}

TEST(CameraModelTest, ThePrincipalRayMeetsTheGroundWhereTrigonometrySays) {
  const PinholeCamera c = Astra();
  const auto g = PixelToGround(c, c.cx_px, c.cy_px);
  ASSERT_TRUE(g.has_value());
  EXPECT_NEAR(g->x(), 0.2 + 0.3 / std::tan(0.25), 1e-9);
  EXPECT_NEAR(g->y(), 0.0, 1e-12);
  EXPECT_EQ(g->z(), 0.0);
  // A pixel 100 px right of centre lands to the right (negative y), further out by the ray.
  const auto right = PixelToGround(c, c.cx_px + 100, c.cy_px);
  ASSERT_TRUE(right.has_value());
  EXPECT_LT(right->y(), -0.1);
  // Yawed 90 degrees left, the same pixel's ground point turns with it.
  PinholeCamera left = c;
  left.yaw_rad = M_PI / 2;
  const auto gl = PixelToGround(left, c.cx_px, c.cy_px);
  ASSERT_TRUE(gl.has_value());
  EXPECT_NEAR(gl->x(), 0.2, 1e-9);
  EXPECT_NEAR(gl->y(), 0.3 / std::tan(0.25), 1e-9);
}

TEST(CameraModelTest, GroundPointsProjectBackToTheirPixels) {
  const PinholeCamera c = Astra();
  for (int v = 200; v < 480; v += 37) {
    for (int u = 0; u < 640; u += 53) {
      const auto g = PixelToGround(c, u, v);
      if (!g) continue;
      const auto px = c.Project(*g);
      ASSERT_TRUE(px.has_value());
      EXPECT_NEAR(px->x(), u, 1e-6);
      EXPECT_NEAR(px->y(), v, 1e-6);
    }
  }
}

TEST(CameraModelTest, AtOrAboveTheHorizonThereIsNoGroundPoint) {
  const PinholeCamera c = Astra();
  // The horizon row: v where the ray is level, cy - fy tan(pitch).
  const double horizon_v = c.cy_px - c.fy_px * std::tan(0.25);
  EXPECT_FALSE(PixelToGround(c, c.cx_px, horizon_v - 1).has_value());
  EXPECT_FALSE(PixelToGround(c, c.cx_px, 0).has_value());
  EXPECT_TRUE(PixelToGround(c, c.cx_px, horizon_v + 30, 100.0).has_value());
  EXPECT_FALSE(PixelToGround(c, c.cx_px, horizon_v + 30, 5.0).has_value());  // beyond range
}

TEST(CameraModelTest, DepthBackProjectsAlongThePixelRays) {
  PinholeCamera c;
  c.width = 4;
  c.height = 3;
  c.fx_px = c.fy_px = 2.0;
  c.cx_px = 1.5;
  c.cy_px = 1.0;
  c.x_m = 0.0;
  c.z_m = 1.0;
  // A wall 2 m ahead, squarely in view: every pixel at depth 2, one without a return.
  std::vector<float> depth(12, 2.0f);
  depth[5] = 0.0f;
  const auto pts = DepthToPoints(c, depth);
  ASSERT_EQ(pts.size(), 11u);
  for (const auto& p : pts) EXPECT_NEAR(p.x(), 2.0, 1e-6);
  // Pixel (0, 0): left of centre is +y (base left), above centre is +z.
  EXPECT_NEAR(pts[0].y(), 2.0 * 1.5 / 2.0, 1e-6);
  EXPECT_NEAR(pts[0].z(), 1.0 + 2.0 * 1.0 / 2.0, 1e-6);
  EXPECT_TRUE(DepthToPoints(c, std::vector<float>(11, 2.0f)).empty());  // wrong size
}

}  // namespace
}  // namespace autopilot::perception
