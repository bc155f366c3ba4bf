#include "autopilot/calibration/camera_lidar.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <utility>
#include <vector>

namespace autopilot::calibration {
namespace {

constexpr int kInnerCols = 9;
constexpr int kInnerRows = 6;
constexpr double kSquareM = 0.08;
constexpr double kCornerNoisePx = 0.3;
constexpr double kRangeNoiseM = 0.01;  // YDLIDAR X4-like

// The lidar 12 cm below and 6 cm behind the camera, turned a few degrees off the nominal
// mounting (lidar x forward -> camera z, lidar y left -> camera -x, lidar z up -> camera -y).
Eigen::Isometry3d TrueCameraFromLidar() {
  Eigen::Matrix3d nominal;
  nominal.col(0) = Eigen::Vector3d(0, 0, 1);
  nominal.col(1) = Eigen::Vector3d(-1, 0, 0);
  nominal.col(2) = Eigen::Vector3d(0, -1, 0);
  const Eigen::Matrix3d offset = (Eigen::AngleAxisd(0.035, Eigen::Vector3d::UnitX()) *
                                  Eigen::AngleAxisd(-0.026, Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(0.052, Eigen::Vector3d::UnitZ()))
                                     .toRotationMatrix();
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = offset * nominal;
  t.translation() = Eigen::Vector3d(0.03, 0.12, -0.06);
  return t;
}

struct Scene {
  std::vector<BoardObservation> observations;
};

// A board at a random pose crossing the lidar plane; `tilt` false keeps every board parallel.
Eigen::Isometry3d RandomBoard(std::mt19937& rng, bool tilt) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> distance(1.2, 2.5);
  const Eigen::Matrix3d rotation =
      tilt ? (Eigen::AngleAxisd(0.5 * unit(rng), Eigen::Vector3d::UnitX()) *
              Eigen::AngleAxisd(0.5 * unit(rng), Eigen::Vector3d::UnitY()) *
              Eigen::AngleAxisd(0.3 * unit(rng), Eigen::Vector3d::UnitZ()))
                 .toRotationMatrix()
           : Eigen::Matrix3d::Identity();
  const Eigen::Vector3d centre_board(0.5 * (kInnerCols - 1) * kSquareM,
                                     0.5 * (kInnerRows - 1) * kSquareM, 0.0);
  const Eigen::Vector3d centre_camera(0.3 * unit(rng), 0.12 + 0.08 * unit(rng), distance(rng));
  Eigen::Isometry3d camera_from_board = Eigen::Isometry3d::Identity();
  camera_from_board.linear() = rotation;
  camera_from_board.translation() = centre_camera - rotation * centre_board;
  return camera_from_board;
}

// The camera's view of the board: noisy corners through a pinhole, then solvePnP.
void ObserveWithCamera(const Eigen::Isometry3d& camera_from_board, std::mt19937& rng,
                       BoardObservation* o) {
  const cv::Matx33d k(600.0, 0.0, 320.0, 0.0, 600.0, 240.0, 0.0, 0.0, 1.0);
  std::normal_distribution<double> noise(0.0, kCornerNoisePx);
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (int r = 0; r < kInnerRows; ++r) {
    for (int c = 0; c < kInnerCols; ++c) {
      const Eigen::Vector3d pb(c * kSquareM, r * kSquareM, 0.0);
      const Eigen::Vector3d pc = camera_from_board * pb;
      object.emplace_back(pb.x(), pb.y(), 0.0);
      image.emplace_back(k(0, 0) * pc.x() / pc.z() + k(0, 2) + noise(rng),
                         k(1, 1) * pc.y() / pc.z() + k(1, 2) + noise(rng));
    }
  }
  cv::Vec3d rvec;
  cv::Vec3d tvec;
  ASSERT_TRUE(cv::solvePnP(object, image, k, cv::noArray(), rvec, tvec));
  cv::Matx33d r;
  cv::Rodrigues(rvec, r);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) o->camera_from_board_rotation(i, j) = r(i, j);
    o->camera_from_board_translation_m(i) = tvec[i];
  }
}

// A 720-beam scan: rays that hit the board (margin of one square included) get its range with
// noise; the others hit a wall 6 m away.
std::vector<LidarReturn> ScanBoard(const Eigen::Isometry3d& camera_from_board,
                                   const Eigen::Isometry3d& camera_from_lidar, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, kRangeNoiseM);
  const Eigen::Isometry3d board_from_lidar = camera_from_board.inverse() * camera_from_lidar;
  std::vector<LidarReturn> scan;
  for (int i = 0; i < 720; ++i) {
    const double a = -M_PI + i * (M_PI / 360.0);
    const Eigen::Vector3d d =
        board_from_lidar.linear() * Eigen::Vector3d(std::cos(a), std::sin(a), 0);
    const Eigen::Vector3d o = board_from_lidar.translation();
    double range = 6.0;
    if (std::abs(d.z()) > 1e-9) {
      const double s = -o.z() / d.z();
      const Eigen::Vector3d hit = o + s * d;
      if (s > 0.0 && hit.x() >= -2 * kSquareM && hit.x() <= (kInnerCols + 1) * kSquareM &&
          hit.y() >= -2 * kSquareM && hit.y() <= (kInnerRows + 1) * kSquareM) {
        range = s;
      }
    }
    scan.push_back({a, range + noise(rng)});
  }
  return scan;
}

std::vector<BoardObservation> MakeObservations(int count, bool tilt, std::mt19937& rng) {
  std::vector<BoardObservation> out;
  for (int i = 0; i < count; ++i) {
    const Eigen::Isometry3d board = RandomBoard(rng, tilt);
    BoardObservation o;
    ObserveWithCamera(board, rng, &o);
    o.scan = ScanBoard(board, TrueCameraFromLidar(), rng);
    out.push_back(std::move(o));
  }
  return out;
}

CameraLidarCalibrator MakeCalibrator() {
  auto c = CameraLidarCalibrator::Create({});
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return std::move(c).value();
}

double RotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / M_PI;
}

// 20 poses, 0.3 px corner noise, 1 cm range noise. Tolerances: rotation within 0.75 deg and
// translation within 10 mm after refinement (the covariance's 1-sigma is 0.15-0.2 deg per axis
// and 0.3-4.5 mm here), the linear solution within 3 deg and 50 mm; the errors inside 4 sigma of
// the reported covariance; the refined residual near the 1 cm range noise.
TEST(CameraLidarTest, RecoversKnownTransform) {
  std::mt19937 rng(42);
  const auto observations = MakeObservations(20, true, rng);
  const auto result = MakeCalibrator().Calibrate(observations);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const Eigen::Isometry3d truth = TrueCameraFromLidar();
  const double rot_deg = RotationErrorDeg(truth, result->camera_from_lidar);
  const Eigen::Vector3d dt = result->camera_from_lidar.translation() - truth.translation();
  const double lin_rot_deg = RotationErrorDeg(truth, result->linear_camera_from_lidar);
  const double lin_t_mm =
      1000.0 * (result->linear_camera_from_lidar.translation() - truth.translation()).norm();
  const Eigen::Matrix<double, 6, 1> sigma = result->covariance.diagonal().cwiseSqrt();
  std::printf(
      "[ camera-lidar ] %d poses, %d points, normal spread %.2f, %d iterations: linear %.3f deg "
      "%.1f mm -> refined %.3f deg, (%.1f, %.1f, %.1f) mm; sigma rot (%.3f %.3f %.3f) deg, "
      "t (%.1f %.1f %.1f) mm; rms plane distance %.1f mm\n",
      result->num_poses_used, result->num_points, result->normal_spread, result->iterations,
      lin_rot_deg, lin_t_mm, rot_deg, 1000 * dt.x(), 1000 * dt.y(), 1000 * dt.z(),
      sigma(0) * 180 / M_PI, sigma(1) * 180 / M_PI, sigma(2) * 180 / M_PI, 1000 * sigma(3),
      1000 * sigma(4), 1000 * sigma(5), 1000 * result->rms_plane_distance_m);
  EXPECT_EQ(result->num_poses_used, 20);
  EXPECT_LT(lin_rot_deg, 3.0);
  EXPECT_LT(lin_t_mm, 50.0);
  EXPECT_LT(rot_deg, 0.75);
  EXPECT_LT(1000.0 * dt.norm(), 10.0);
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(dt(i)), 4.0 * sigma(3 + i)) << i;
  EXPECT_GT(sigma(0), 0.0);
  EXPECT_NEAR(result->rms_plane_distance_m, kRangeNoiseM, 0.004);
  for (const auto& p : result->poses) {
    EXPECT_TRUE(p.used) << p.index << ": " << p.reason;
    EXPECT_GE(p.num_board_points, 8);
  }
}

TEST(CameraLidarTest, RejectsParallelBoards) {
  std::mt19937 rng(1);
  const auto result = MakeCalibrator().Calibrate(MakeObservations(12, false, rng));
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("degenerate board poses"), std::string::npos)
      << result.status().ToString();
}

TEST(CameraLidarTest, RejectsTooFewPoses) {
  std::mt19937 rng(2);
  auto observations = MakeObservations(4, true, rng);
  const auto result = MakeCalibrator().Calibrate(observations);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("too few poses: 4 of 4"), std::string::npos)
      << result.status().ToString();
}

TEST(CameraLidarTest, SkipsPoseWithoutBoardInWindowWithReason) {
  std::mt19937 rng(3);
  auto observations = MakeObservations(8, true, rng);
  for (auto& r : observations[2].scan) r.range_m = 6.0;  // the board left the scan plane
  const auto result = MakeCalibrator().Calibrate(observations);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->num_poses_used, 7);
  EXPECT_FALSE(result->poses[2].used);
  EXPECT_NE(result->poses[2].reason.find("0 points"), std::string::npos) << result->poses[2].reason;
}

TEST(CameraLidarTest, RejectsBadOptions) {
  CameraLidarCalibrator::Options o;
  o.min_angle_rad = 1.0;
  o.max_angle_rad = 0.5;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.min_poses = 4;
  EXPECT_FALSE(CameraLidarCalibrator::Create(o).ok());
  EXPECT_TRUE(CameraLidarCalibrator::Options{}.Validate().ok());
}

}  // namespace
}  // namespace autopilot::calibration
