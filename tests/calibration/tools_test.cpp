// The calibration tools end to end: captures written to a temporary folder (rendered checkerboard
// images, lidar scans, CSV logs), the tool run on them, its TOML block read back by the strict
// reader and compared with the truth.
#include "autopilot/calibration/tools.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/calibration/calibration_file.hpp"
#include "synthetic_board.hpp"

namespace autopilot::calibration {
namespace {

namespace fs = std::filesystem;
using testing::BoardGeometry;
using testing::BoardRenderer;
using testing::Pose;

class ToolsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("autopilot_calib_tools_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  static void WriteImage(const GrayImage& g, const fs::path& path) {
    const cv::Mat m(g.height_px, g.width_px, CV_8UC1, const_cast<std::uint8_t*>(g.pixels.data()));
    ASSERT_TRUE(cv::imwrite(path.string(), m));
  }
  static CalibrationFile ReadBlock(const fs::path& path) {
    auto file = core::ConfigFile::Load(path.string());
    EXPECT_TRUE(file.ok()) << file.status().ToString();
    auto cal = ReadCalibrationFile(*file);
    EXPECT_TRUE(cal.ok()) << cal.status().ToString();
    return cal.ok() ? *cal : CalibrationFile{};
  }
  static std::string ReadText(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

  fs::path dir_;
};

CameraIntrinsics Camera() {
  CameraIntrinsics k;
  k.width_px = 640;
  k.height_px = 480;
  k.fx_px = 540.0;
  k.fy_px = 538.0;
  k.cx_px = 321.0;
  k.cy_px = 238.5;
  k.k1 = -0.12;
  k.k2 = 0.03;
  return k;
}

// Camera tool: 9 sharp views + a blurred one + an unreadable file. The intrinsics within 1 %
// (focal) and 3 px (centre) from these few views; the bad inputs reported, not fatal.
const BoardRenderer& Renderer() {
  static const BoardRenderer* renderer = new BoardRenderer(Camera(), BoardGeometry{});
  return *renderer;
}

TEST_F(ToolsTest, CameraToolWritesReadableBlock) {
  const BoardGeometry board;
  const BoardRenderer& renderer = Renderer();
  std::mt19937 rng(17);
  int n = 0;
  while (n < 10) {
    const Pose p = testing::RandomBoardPose(board, 0.55, 0.9, 0.6, rng);
    if (!renderer.FullyVisible(p, 12.0)) continue;
    WriteImage(renderer.Render(p, 2.0, n == 9 ? 2.5 : 0.0, rng),
               dir_ / ("view_" + std::to_string(n) + ".png"));
    ++n;
  }
  std::ofstream(dir_ / "view_x.png") << "not an image";
  CameraToolArgs args;
  args.images = {dir_.string()};
  args.square_size_m = board.square_size_m;
  args.out_path = (dir_ / "camera.toml").string();
  std::ostringstream out;
  std::ostringstream err;
  ASSERT_EQ(RunCameraCalibration(args, out, err), 0) << err.str();
  EXPECT_NE(out.str().find("view_9.png: rejected: blurred"), std::string::npos) << out.str();
  EXPECT_NE(err.str().find("cannot read image"), std::string::npos) << err.str();
  const CalibrationFile cal = ReadBlock(args.out_path);
  ASSERT_TRUE(cal.camera);
  EXPECT_NEAR(cal.camera->fx_px, 540.0, 5.4);
  EXPECT_NEAR(cal.camera->fy_px, 538.0, 5.4);
  EXPECT_NEAR(cal.camera->cx_px, 321.0, 3.0);
  EXPECT_NEAR(cal.camera->cy_px, 238.5, 3.0);
  EXPECT_NEAR(cal.camera->k1, -0.12, 0.03);
}

// Camera-lidar tool: 8 rendered poses with their scans, the [camera] block as the intrinsics.
// Tolerances: rotation 1.5 deg, translation 20 mm (8 poses, 1 cm range noise).
TEST_F(ToolsTest, CameraLidarToolRecoversTransform) {
  const BoardGeometry board;
  const BoardRenderer& renderer = Renderer();
  Pose lidar;
  lidar.rotation = cv::Matx33d(0, -1, 0, 0, 0, -1, 1, 0, 0) *
                   testing::RotationFromVector(cv::Vec3d(0.02, -0.03, 0.04));
  lidar.translation_m = cv::Vec3d(0.03, 0.08, -0.05);
  std::mt19937 rng(31);
  const fs::path poses = dir_ / "poses";
  fs::create_directories(poses);
  int n = 0;
  while (n < 8) {
    Pose p = testing::RandomBoardPose(board, 0.6, 0.9, 0.5, rng);
    // Put the board's middle row near the lidar plane (8 cm below the camera).
    const cv::Vec3d centre = p.rotation * cv::Vec3d(0.16, 0.1, 0.0) + p.translation_m;
    p.translation_m[1] += 0.08 - centre[1];
    if (!renderer.FullyVisible(p, 12.0)) continue;
    const std::string stem = "pose_" + std::to_string(n);
    WriteImage(renderer.Render(p, 2.0, 0.0, rng), poses / (stem + ".png"));
    std::ofstream scan(poses / (stem + ".csv"));
    scan << "angle_rad,range_m\n";
    for (const auto& r : testing::ScanBoard(p, lidar, board, 0.01, rng)) {
      scan << r.angle_rad << "," << r.range_m << "\n";
    }
    ++n;
  }
  std::ofstream(dir_ / "camera.toml") << CameraBlock(Camera(), "truth");
  CameraLidarToolArgs args;
  args.poses_dir = poses.string();
  args.camera_file = (dir_ / "camera.toml").string();
  args.square_size_m = board.square_size_m;
  args.max_range_m = 2.0;
  args.out_path = (dir_ / "camera_lidar.toml").string();
  std::ostringstream out;
  std::ostringstream err;
  ASSERT_EQ(RunCameraLidarCalibration(args, out, err), 0) << err.str() << out.str();
  const CalibrationFile cal = ReadBlock(args.out_path);
  ASSERT_TRUE(cal.camera_from_lidar);
  Eigen::Matrix3d truth_r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) truth_r(i, j) = lidar.rotation(i, j);
  }
  const double rot_deg =
      Eigen::AngleAxisd(truth_r.transpose() * cal.camera_from_lidar->linear()).angle() * 180 / M_PI;
  const Eigen::Vector3d dt =
      cal.camera_from_lidar->translation() -
      Eigen::Vector3d(lidar.translation_m[0], lidar.translation_m[1], lidar.translation_m[2]);
  std::printf("[ tools ] camera-lidar from rendered poses: %.3f deg, %.1f mm\n%s", rot_deg,
              1000 * dt.norm(), out.str().c_str());
  EXPECT_LT(rot_deg, 1.5);
  EXPECT_LT(dt.norm(), 0.02);
}

TEST_F(ToolsTest, ImuToolOnRealCaptureWritesGyroBias) {
  ImuToolArgs args;
  args.csv_path =
      std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/calib_imu/mpu9250_furukawa_int_first6s.csv";
  args.time_column = "ms";
  args.time_scale_s = 1e-3;
  args.gyro_columns = {"RAW_Gyro X2", "RAW_Gyro Y2", "RAW_Gyro Z2"};
  args.gyro_scale_radps = M_PI / 180.0 / 65.5;
  args.accel_columns = {"RAW_Acc X2", "RAW_Acc Y2", "RAW_Acc Z2"};
  args.accel_scale_mps2 = 9.80665 / 8192.0;
  args.out_path = (dir_ / "imu.toml").string();
  std::ostringstream out;
  std::ostringstream err;
  ASSERT_EQ(RunImuCalibration(args, out, err), 0) << err.str();
  // One still position only: the accelerometer part says why and is left out.
  EXPECT_NE(out.str().find("too few positions"), std::string::npos) << out.str();
  const CalibrationFile cal = ReadBlock(args.out_path);
  ASSERT_TRUE(cal.gyro_bias_radps);
  EXPECT_FALSE(cal.accel);
  EXPECT_NEAR(cal.gyro_bias_radps->z() * 180 / M_PI, -5.8, 0.3);
  args.gyro_columns[0] = "RAW_Gyro X9";
  EXPECT_EQ(RunImuCalibration(args, out, err), 2);
  EXPECT_NE(err.str().find("no column 'RAW_Gyro X9'"), std::string::npos);
}

TEST_F(ToolsTest, MagToolFallsBackToHardIronOnCapCoverage) {
  MagToolArgs args;
  args.csv_path =
      std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/calib_imu/xio_fusion_mag_every10th.csv";
  args.columns = {"Magnetometer X (uT)", "Magnetometer Y (uT)", "Magnetometer Z (uT)"};
  args.out_path = (dir_ / "mag.toml").string();
  std::ostringstream out;
  std::ostringstream err;
  ASSERT_EQ(RunMagCalibration(args, out, err), 0) << err.str();
  EXPECT_NE(out.str().find("falling back to the sphere"), std::string::npos) << out.str();
  const CalibrationFile cal = ReadBlock(args.out_path);
  ASSERT_TRUE(cal.magnetometer);
  EXPECT_TRUE(cal.magnetometer->soft_iron.isIdentity());
  EXPECT_NEAR(cal.magnetometer->field_strength_ut, 40.0, 1.0);
}

TEST_F(ToolsTest, SteeringToolRejectsMissingColumnsAndFitsLog) {
  const fs::path log = dir_ / "manoeuvre.csv";
  {
    std::ofstream f(log);
    f << "time_s,servo_goal_ticks,duty_permille,speed_mps,yaw_rate_radps\n";
    // Steady steps: angle = (ticks - 2060) / 750 rad, speed = 0.0015 (duty - 80) m/s.
    double t = 0.0;
    for (int duty : {300, 600}) {
      for (int off : {-300, -150, 0, 150, 300}) {
        const int ticks = 2060 + off;
        const double v = 0.0015 * (duty - 80);
        const double yaw_rate = v * std::tan(off / 750.0) / 0.26;
        for (int i = 0; i < 200; ++i, t += 0.01) {
          f << t << "," << ticks << "," << duty << "," << v << "," << yaw_rate << "\n";
        }
      }
    }
  }
  SteeringToolArgs args;
  args.log_path = log.string();
  args.out_path = (dir_ / "steering.toml").string();
  std::ostringstream out;
  std::ostringstream err;
  ASSERT_EQ(RunSteeringCalibration(args, out, err), 0) << err.str();
  const CalibrationFile cal = ReadBlock(args.out_path);
  ASSERT_TRUE(cal.steering);
  EXPECT_NEAR(cal.steering->servo_centre_ticks, 2060, 1);
  EXPECT_NEAR(cal.steering->servo_left_ticks, 2360, 2);
  EXPECT_NEAR(cal.steering->steering_left_mrad, 400, 2);
  EXPECT_NEAR(cal.steering->forward_deadband_permille, 80.0, 1.0);
  std::ofstream(dir_ / "bad.csv") << "time_s,servo\n0,1\n";
  args.log_path = (dir_ / "bad.csv").string();
  EXPECT_EQ(RunSteeringCalibration(args, out, err), 2);
  EXPECT_NE(err.str().find("no column 'servo_goal_ticks'"), std::string::npos) << err.str();
}

}  // namespace
}  // namespace autopilot::calibration
