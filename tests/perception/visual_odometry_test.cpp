// RGB-D visual odometry on sequences the simulator renders of the campus with known motion.

#include "autopilot/perception/visual_odometry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <random>

#include "autopilot/sim/depth_render.hpp"
#include "autopilot/sim/site.hpp"
#include "autopilot/sim/world.hpp"
#include "rendered_camera.hpp"

namespace autopilot {
namespace {

struct Pose {
  double x, y, yaw;
};

const sim::World& Campus() {
  static const sim::World world = [] {
    auto site = sim::LoadSite(std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/site.toml");
    EXPECT_TRUE(site.ok());
    sim::World::Options o = sim::WorldOptionsFromSite(*site, 1);
    o.pedestrians = 0;  // a static scene: the motion is the camera's alone
    auto w = sim::World::FromOsmFile(site->map_path, o);
    EXPECT_TRUE(w.ok()) << w.status().ToString();
    return std::move(w).value();
  }();
  return world;
}

perception::PinholeCamera Astra320() {
  perception::PinholeCamera c;
  c.width = 320;
  c.height = 240;
  c.fx_px = c.fy_px = 285.0;
  c.cx_px = 159.5;
  c.cy_px = 119.5;
  c.x_m = 0.2;
  c.z_m = 0.3;
  c.pitch_rad = 14.0 * M_PI / 180.0;
  return c;
}

// `pitch_rad` NaN: the mount's.
sim::RgbdImage Frame(const perception::PinholeCamera& c, const Pose& base, double brightness = 1.0,
                     double pitch_rad = std::nan(""), std::mt19937_64* rng = nullptr,
                     double pixel_noise = 0.0) {
  const sim::DepthCameraModel m = testing::SimModelOf(c);
  const double cy = std::cos(base.yaw), sy = std::sin(base.yaw);
  return sim::RenderRgbd(Campus(),
                         {base.x + cy * c.x_m, base.y + sy * c.x_m, c.z_m, base.yaw,
                          std::isnan(pitch_rad) ? c.pitch_rad : pitch_rad},
                         m, brightness, rng, pixel_noise);
}

TEST(VisualOdometryTest, FollowsAKnownArcOnTheRenderedCampus) {
  const auto c = Astra320();
  auto vo = perception::RgbdOdometry::Create(c, {});
  ASSERT_TRUE(vo.ok()) << vo.status().ToString();
  // Beside the building south of the default start, driving east on a gentle left arc:
  // 8 cm and 1.1 degrees a frame (0.8 m/s, 0.2 rad/s at 10 Hz).
  Pose p{-19.5, -35.0, 0.0};
  const sim::RgbdImage first = Frame(c, p);
  EXPECT_EQ((*vo)->Process(first.rgb, first.depth_m).reason, "first frame");
  double worst_xy = 0.0, worst_yaw = 0.0;
  int valid = 0;
  for (int k = 0; k < 15; ++k) {
    const Pose prev = p;
    p.yaw += 0.02;
    p.x += 0.08 * std::cos(prev.yaw + 0.01);
    p.y += 0.08 * std::sin(prev.yaw + 0.01);
    const sim::RgbdImage img = Frame(c, p);
    const perception::VoResult r = (*vo)->Process(img.rgb, img.depth_m);
    ASSERT_TRUE(r.valid) << "frame " << k << ": " << r.reason;
    ++valid;
    // The truth increment in the previous base_link.
    const double dx = p.x - prev.x, dy = p.y - prev.y;
    const double tx = std::cos(prev.yaw) * dx + std::sin(prev.yaw) * dy;
    const double ty = -std::sin(prev.yaw) * dx + std::cos(prev.yaw) * dy;
    worst_xy = std::max({worst_xy, std::abs(r.dx_m - tx), std::abs(r.dy_m - ty)});
    worst_yaw = std::max(worst_yaw, std::abs(r.dyaw_rad - 0.02));
    EXPECT_GE(r.inliers, 25);
  }
  std::printf("[ vo       ] %d frames: worst increment error %.4f m, %.5f rad\n", valid, worst_xy,
              worst_yaw);
  EXPECT_LT(worst_xy, 0.02);
  EXPECT_LT(worst_yaw, 0.01);
}

// Dusk light (0.45) and 3 DN of sensor noise: fewer, noisier corners, the same motion.
TEST(VisualOdometryTest, TracksInDimNoisyLight) {
  const auto c = Astra320();
  auto vo = perception::RgbdOdometry::Create(c, {});
  ASSERT_TRUE(vo.ok());
  std::mt19937_64 rng(5);
  Pose p{-19.5, -35.0, 0.0};
  const sim::RgbdImage first = Frame(c, p, 0.45, std::nan(""), &rng, 3.0);
  (*vo)->Process(first.rgb, first.depth_m);
  double worst = 0.0;
  for (int k = 0; k < 10; ++k) {
    p.x += 0.08;
    const sim::RgbdImage img = Frame(c, p, 0.45, std::nan(""), &rng, 3.0);
    const perception::VoResult r = (*vo)->Process(img.rgb, img.depth_m);
    ASSERT_TRUE(r.valid) << "frame " << k << ": " << r.reason;
    worst = std::max({worst, std::abs(r.dx_m - 0.08), std::abs(r.dy_m)});
  }
  std::printf("[ vo       ] dim and noisy: worst increment error %.4f m\n", worst);
  EXPECT_LT(worst, 0.02);
}

TEST(VisualOdometryTest, DarkBlurredAndFeaturelessFramesFailSoftAndSaySo) {
  const auto c = Astra320();
  auto vo = perception::RgbdOdometry::Create(c, {});
  ASSERT_TRUE(vo.ok());
  const Pose p{-19.5, -35.0, 0.0};
  const sim::RgbdImage dark = Frame(c, p, 0.05);
  EXPECT_EQ((*vo)->Process(dark.rgb, dark.depth_m).reason.rfind("too dark", 0), 0u);
  // Into the sky: smooth, no corners.
  const sim::RgbdImage sky = Frame(c, p, 1.0, -0.9);
  const perception::VoResult s = (*vo)->Process(sky.rgb, sky.depth_m);
  EXPECT_FALSE(s.valid);
  EXPECT_TRUE(s.reason.rfind("blurred", 0) == 0 || s.reason.rfind("featureless", 0) == 0)
      << s.reason;
  // A good frame smeared by motion blur.
  sim::RgbdImage blur = Frame(c, p);
  cv::Mat m(c.height, c.width, CV_8UC3, blur.rgb.data());
  cv::GaussianBlur(m, m, cv::Size(0, 0), 6.0);
  EXPECT_EQ((*vo)->Process(blur.rgb, blur.depth_m).reason.rfind("blurred", 0), 0u);
  // A good one after them is a fresh start, then tracking resumes.
  const sim::RgbdImage good = Frame(c, p);
  EXPECT_EQ((*vo)->Process(good.rgb, good.depth_m).reason, "first frame");
  const sim::RgbdImage next = Frame(c, {p.x + 0.05, p.y, 0.0});
  const perception::VoResult r = (*vo)->Process(next.rgb, next.depth_m);
  EXPECT_TRUE(r.valid) << r.reason;
  EXPECT_NEAR(r.dx_m, 0.05, 0.02);
  EXPECT_FALSE((*vo)->Process(std::vector<std::uint8_t>(5), next.depth_m).valid);
}

}  // namespace
}  // namespace autopilot
