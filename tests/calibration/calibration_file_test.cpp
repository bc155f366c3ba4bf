#include "autopilot/calibration/calibration_file.hpp"

#include <gtest/gtest.h>

#include <string>

namespace autopilot::calibration {
namespace {

core::StatusOr<CalibrationFile> ReadText(const std::string& text) {
  auto file = core::ConfigFile::Parse(text, "calibration.toml");
  if (!file.ok()) return file.status();
  return ReadCalibrationFile(*file);
}

TEST(CalibrationFileTest, EveryBlockRoundTrips) {
  CameraIntrinsics k;
  k.width_px = 640;
  k.height_px = 480;
  k.fx_px = 540.25;
  k.fy_px = 536.5;
  k.cx_px = 322.1;
  k.cy_px = 236.7;
  k.k1 = -0.21;
  k.k2 = 0.06;
  k.p1 = 0.0012;
  k.p2 = -0.0008;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(0.03, 0.12, -0.06);
  AccelCorrection a;
  a.bias_mps2 = Eigen::Vector3d(0.1, -0.2, 0.3);
  a.transform << 1.02, 0, 0, 0.01, 0.98, 0, -0.02, 0.01, 1.01;
  MagCorrection m;
  m.hard_iron_ut = Eigen::Vector3d(12, -7, 30);
  m.soft_iron << 1.1, 0.02, 0, 0.02, 0.95, 0.01, 0, 0.01, 1.0;
  m.field_strength_ut = 48.5;
  SteeringCorrection s;
  s.servo_centre_ticks = 2071;
  s.servo_left_ticks = 2400;
  s.servo_right_ticks = 1760;
  s.steering_left_mrad = 430;
  s.steering_right_mrad = -440;
  s.forward_deadband_permille = 80.5;
  s.forward_mps_per_permille = 0.0017;
  const std::string text = CameraBlock(k, "from 14 views") + CameraLidarBlock(t, "") +
                           ImuBlock(Eigen::Vector3d(0.01, -0.02, 0.003), a, "imu") +
                           MagnetometerBlock(m, "mag") + SteeringBlock(s, "steering");
  const auto f = ReadText(text);
  ASSERT_TRUE(f.ok()) << f.status().ToString() << "\n" << text;
  ASSERT_TRUE(f->camera && f->camera_from_lidar && f->gyro_bias_radps && f->accel &&
              f->magnetometer && f->steering);
  EXPECT_EQ(f->camera->width_px, 640);
  EXPECT_DOUBLE_EQ(f->camera->fx_px, 540.25);
  EXPECT_NEAR(f->camera->p2, -0.0008, 1e-12);
  EXPECT_TRUE(f->camera_from_lidar->isApprox(t, 1e-9));
  EXPECT_NEAR(f->gyro_bias_radps->y(), -0.02, 1e-12);
  EXPECT_TRUE(f->accel->transform.isApprox(a.transform, 1e-9));
  EXPECT_TRUE(f->magnetometer->soft_iron.isApprox(m.soft_iron, 1e-9));
  EXPECT_EQ(f->steering->servo_centre_ticks, 2071);
  EXPECT_EQ(f->steering->steering_right_mrad, -440);
  EXPECT_DOUBLE_EQ(f->steering->forward_deadband_permille, 80.5);
}

TEST(CalibrationFileTest, StrictAboutKeys) {
  CameraIntrinsics k;
  k.width_px = 640;
  k.height_px = 480;
  k.fx_px = 500;
  k.fy_px = 500;
  std::string text = CameraBlock(k, "");
  EXPECT_TRUE(ReadText(text).ok());
  // Misspelt key.
  const auto misspelt = ReadText(text + "fz_px = 3.0\n");
  ASSERT_FALSE(misspelt.ok());
  EXPECT_NE(misspelt.status().message().find("fz_px"), std::string::npos)
      << misspelt.status().ToString();
  // A missing key in a present block.
  const auto missing = ReadText("[camera]\nwidth_px = 640\n");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("camera.height_px"), std::string::npos)
      << missing.status().ToString();
  // Out of range.
  const auto range = ReadText("[steering]\nservo_centre_ticks = 5000\n");
  EXPECT_FALSE(range.ok());
  // A block nobody reads.
  const auto unknown = ReadText("[lidar_imu]\nx_m = 1.0\n");
  EXPECT_FALSE(unknown.ok());
}

}  // namespace
}  // namespace autopilot::calibration
