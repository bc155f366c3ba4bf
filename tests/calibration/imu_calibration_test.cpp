#include "autopilot/calibration/imu_calibration.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "autopilot/calibration/csv_table.hpp"
#include "autopilot/calibration/sphere_fit.hpp"

namespace autopilot::calibration {
namespace {

constexpr double kG = 9.80665;
constexpr double kDegToRad = M_PI / 180.0;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// 200 Hz: 3 s turning, 5 s still with a known bias, 2 s turning.
std::vector<ImuSample> GyroStream(const Eigen::Vector3d& bias, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, 0.002);
  std::vector<ImuSample> out;
  for (int i = 0; i < 2000; ++i) {
    ImuSample s;
    s.time_s = i * 0.005;
    const bool still = s.time_s >= 3.0 && s.time_s < 8.0;
    const double turn = still ? 0.0 : 0.8 * std::sin(2.0 * s.time_s);
    s.gyro_radps = bias + Eigen::Vector3d(turn, -0.5 * turn, 0.3 * turn) +
                   Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    s.accel_mps2 = Eigen::Vector3d(0, 0, kG) + 0.02 * Eigen::Vector3d(noise(rng), noise(rng), 0);
    out.push_back(s);
  }
  return out;
}

// Tolerance: 4 sigma of the mean of ~1000 samples of 0.002 rad/s noise (2.5e-4 rad/s).
TEST(GyroBiasTest, RecoversBiasFromStillInterval) {
  std::mt19937 rng(9);
  const Eigen::Vector3d bias(0.012, -0.021, 0.0045);
  const auto r = EstimateGyroBias(GyroStream(bias, rng), {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  std::printf("[ imu ] gyro bias error (%.2e %.2e %.2e) rad/s, window %.2f-%.2f s\n",
              r->bias_radps.x() - bias.x(), r->bias_radps.y() - bias.y(),
              r->bias_radps.z() - bias.z(), r->interval.start_s, r->interval.end_s);
  EXPECT_LT((r->bias_radps - bias).cwiseAbs().maxCoeff(), 2.5e-4);
  EXPECT_GE(r->interval.start_s, 3.0 - 0.05);
  EXPECT_LE(r->interval.end_s, 8.0 + 0.05);
  EXPECT_GT(r->sigma_radps.minCoeff(), 0.0);
}

TEST(GyroBiasTest, RejectsMovingSensorWithReason) {
  std::mt19937 rng(9);
  auto samples = GyroStream(Eigen::Vector3d::Zero(), rng);
  samples.resize(600);  // only the first 3 s, turning
  const auto r = EstimateGyroBias(samples, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("sensor not still"), std::string::npos)
      << r.status().ToString();
  EXPECT_FALSE(EstimateGyroBias({}, {}).ok());
}

// Raw readings a_raw = T^-1 g_body + b for gravity g_body in the sensor frame, with noise.
struct AccelTruth {
  Eigen::Matrix3d transform;
  Eigen::Vector3d bias;
};

std::vector<Eigen::Vector3d> Positions(const AccelTruth& truth, int extra_random, double noise,
                                       std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<Eigen::Vector3d> up;
  for (int k = 0; k < 3; ++k) {
    for (double sign : {1.0, -1.0}) {
      // A face of the box on the table, tilted by up to ~2 deg.
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      d(k) = sign;
      d += 0.03 * Eigen::Vector3d(n(rng), n(rng), n(rng));
      up.push_back(d.normalized());
    }
  }
  for (int i = 0; i < extra_random; ++i) {
    up.push_back(Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized());
  }
  std::vector<Eigen::Vector3d> out;
  for (const auto& u : up) {
    out.push_back(truth.transform.inverse() * (kG * u) + truth.bias +
                  noise * Eigen::Vector3d(n(rng), n(rng), n(rng)));
  }
  return out;
}

// Tolerances: bias within 0.02 m/s^2 and T within 3e-3 with 3 mm/s^2 of noise on the means.
TEST(AccelCalibrationTest, BiasScaleFromSixPositions) {
  std::mt19937 rng(4);
  AccelTruth truth{Eigen::Vector3d(1.021, 0.983, 1.012).asDiagonal(),
                   Eigen::Vector3d(0.15, -0.21, 0.32)};
  auto calibrator = AccelCalibrator::Create({});
  ASSERT_TRUE(calibrator.ok());
  const auto r = calibrator->Fit(Positions(truth, 0, 0.003, rng));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  std::printf(
      "[ imu ] accel 6-position: bias error %.4f m/s^2, scale error %.5f, rms %.4f "
      "(raw %.4f) m/s^2\n",
      (r->bias_mps2 - truth.bias).cwiseAbs().maxCoeff(),
      (r->transform - truth.transform).cwiseAbs().maxCoeff(), r->rms_residual_mps2,
      r->raw_rms_residual_mps2);
  EXPECT_LT((r->bias_mps2 - truth.bias).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_LT((r->transform - truth.transform).cwiseAbs().maxCoeff(), 3e-3);
  EXPECT_LT(r->rms_residual_mps2, 0.01);
  EXPECT_GT(r->raw_rms_residual_mps2, 10 * r->rms_residual_mps2);
}

TEST(AccelCalibrationTest, MisalignmentFromManyPositions) {
  std::mt19937 rng(5);
  Eigen::Matrix3d t;
  t << 1.021, 0.0, 0.0, 0.012, 0.983, 0.0, -0.015, 0.021, 1.012;
  AccelTruth truth{t, Eigen::Vector3d(0.15, -0.21, 0.32)};
  AccelCalibrator::Options options;
  options.model = AccelCalibrator::Model::kMisalignment;
  auto calibrator = AccelCalibrator::Create(options);
  ASSERT_TRUE(calibrator.ok());
  const auto r = calibrator->Fit(Positions(truth, 18, 0.003, rng));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  std::printf("[ imu ] accel misalignment: bias error %.4f m/s^2, T error %.5f, rms %.4f m/s^2\n",
              (r->bias_mps2 - truth.bias).cwiseAbs().maxCoeff(),
              (r->transform - truth.transform).cwiseAbs().maxCoeff(), r->rms_residual_mps2);
  EXPECT_LT((r->bias_mps2 - truth.bias).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_LT((r->transform - truth.transform).cwiseAbs().maxCoeff(), 3e-3);
}

TEST(AccelCalibrationTest, RejectsPoorCoverageAndTooFewPositions) {
  std::mt19937 rng(6);
  AccelTruth truth{Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()};
  auto positions = Positions(truth, 0, 0.003, rng);
  auto calibrator = AccelCalibrator::Create({});
  ASSERT_TRUE(calibrator.ok());
  // Only z up and down, repeated: x and y never see gravity.
  std::vector<Eigen::Vector3d> z_only = {positions[4], positions[5], positions[4],
                                         positions[5], positions[4], positions[5]};
  const auto r = calibrator->Fit(z_only);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("do not cover axis x"), std::string::npos)
      << r.status().ToString();
  positions.resize(5);
  EXPECT_NE(calibrator->Fit(positions).status().message().find("too few positions"),
            std::string::npos);
}

// Still positions found in a stream: six 3 s rests separated by 1 s turns.
TEST(AccelCalibrationTest, PositionsFromStream) {
  std::mt19937 rng(8);
  std::normal_distribution<double> n(0.0, 0.02);
  const Eigen::Vector3d faces[6] = {{kG, 0, 0},  {-kG, 0, 0}, {0, kG, 0},
                                    {0, -kG, 0}, {0, 0, kG},  {0, 0, -kG}};
  std::vector<ImuSample> stream;
  double t = 0.0;
  for (const auto& face : faces) {
    for (int i = 0; i < 800; ++i, t += 0.005) {
      const bool turning = i >= 600;
      ImuSample s;
      s.time_s = t;
      s.gyro_radps = Eigen::Vector3d(turning ? 1.5 : 0.0, 0, 0) + Eigen::Vector3d(n(rng), 0, 0);
      s.accel_mps2 = face + Eigen::Vector3d(n(rng), n(rng), n(rng)) +
                     (turning ? Eigen::Vector3d(3, -3, 2) : Eigen::Vector3d::Zero());
      stream.push_back(s);
    }
  }
  StillnessOptions still;
  still.window_s = 1.0;
  still.max_gyro_std_radps = 0.05;
  const auto means = PositionMeans(FindStillWindows(stream, still), 1.0);
  ASSERT_EQ(means.size(), 6u);
  for (size_t i = 0; i < 6; ++i) EXPECT_LT((means[i] - faces[i]).norm(), 0.05) << i;
}

Eigen::Matrix3d Normalised(const Eigen::Matrix3d& a) { return a / std::cbrt(a.determinant()); }

// Soft iron A (symmetric, stretched 15 % and squashed 10 % along turned axes), hard iron b, a
// 48 uT field, 0.3 uT noise. Tolerances: b within 0.3 uT, the shape of A (det-normalised) within
// 0.01; the corrected norm's spread below 0.4 uT while the sphere fit leaves more than 2 uT.
TEST(EllipsoidFitTest, RecoversHardAndSoftIron) {
  std::mt19937 rng(12);
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Matrix3d rot = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
  const Eigen::Matrix3d a_true =
      rot * Eigen::Vector3d(1.15, 0.9, 1.0).asDiagonal() * rot.transpose();
  const Eigen::Vector3d b_true(12.0, -7.0, 30.0);
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i < 600; ++i) {
    const Eigen::Vector3d u = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    samples.push_back(a_true.inverse() * (48.0 * u) + b_true +
                      0.3 * Eigen::Vector3d(n(rng), n(rng), n(rng)));
  }
  auto fitter = EllipsoidFitter::Create({});
  ASSERT_TRUE(fitter.ok());
  const auto r = fitter->Fit(samples);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const double shape_err = (Normalised(r->soft_iron) - Normalised(a_true)).cwiseAbs().maxCoeff();
  std::printf(
      "[ imu ] ellipsoid: hard iron error %.3f uT, shape error %.4f; norm std raw %.2f, "
      "sphere %.2f, ellipsoid %.3f uT, %d iterations\n",
      (r->hard_iron_ut - b_true).norm(), shape_err, r->raw_norm_std_ut, r->sphere_norm_std_ut,
      r->corrected_norm_std_ut, r->iterations);
  EXPECT_LT((r->hard_iron_ut - b_true).cwiseAbs().maxCoeff(), 0.3);
  EXPECT_LT(shape_err, 0.01);
  EXPECT_LT(r->corrected_norm_std_ut, 0.4);
  EXPECT_GT(r->sphere_norm_std_ut, 2.0);
}

TEST(EllipsoidFitTest, RejectsPlanarSamples) {
  std::vector<Eigen::Vector3d> ring;
  for (int i = 0; i < 200; ++i) {
    const double a = 2 * M_PI * i / 200;
    ring.emplace_back(40 * std::cos(a), 40 * std::sin(a), 5.0);
  }
  auto fitter = EllipsoidFitter::Create({});
  ASSERT_TRUE(fitter.ok());
  const auto r = fitter->Fit(ring);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("plane"), std::string::npos) << r.status().ToString();
}

// The real MPU9250 capture (committed 6 s copy, tests/data/calib_imu): sensor 2 lies still.
// Sanity figures: the stillness check passes, the bias of the first and second halves of the
// window agree within 0.2 deg/s (0.11 measured: the bias wanders at low frequency), each axis's
// bias is within the MPU9250's +-8 deg/s initial zero-rate tolerance band used here, and the still
// accelerometer norm is 1 g within 2 %.
std::vector<ImuSample> MpuSensor(const CsvTable& table, int sensor, size_t first, size_t last) {
  std::vector<ImuSample> out;
  const int base = 2 + 6 * (sensor - 1);
  for (size_t i = first; i < std::min(last, table.rows.size()); ++i) {
    const auto& r = table.rows[i];
    ImuSample s;
    s.time_s = r[1] * 1e-3;
    for (int k = 0; k < 3; ++k) {
      s.accel_mps2(k) = r[static_cast<size_t>(base + k)] / 8192.0 * kG;
      s.gyro_radps(k) = r[static_cast<size_t>(base + 3 + k)] / 65.5 * kDegToRad;
    }
    out.push_back(s);
  }
  return out;
}

TEST(RealImuTest, Mpu9250GyroBiasAtRest) {
  const auto table = ParseCsv(ReadFile(std::string(AUTOPILOT_SOURCE_DIR) +
                                       "/tests/data/calib_imu/mpu9250_furukawa_int_first6s.csv"));
  ASSERT_TRUE(table.ok()) << table.status().ToString();
  ASSERT_EQ(table->rows.size(), 3000u);
  const auto samples = MpuSensor(*table, 2, 0, 3000);
  StillnessOptions options;
  options.window_s = 2.0;
  const auto full = EstimateGyroBias(samples, options);
  ASSERT_TRUE(full.ok()) << full.status().ToString();
  const auto first = EstimateGyroBias(MpuSensor(*table, 2, 0, 1500), options);
  const auto second = EstimateGyroBias(MpuSensor(*table, 2, 1500, 3000), options);
  ASSERT_TRUE(first.ok() && second.ok());
  const Eigen::Vector3d bias_dps = full->bias_radps / kDegToRad;
  const double halves_dps =
      (first->bias_radps - second->bias_radps).cwiseAbs().maxCoeff() / kDegToRad;
  const double g_norm = full->interval.accel_mean_mps2.norm() / kG;
  std::printf(
      "[ imu ] MPU9250 sensor 2: gyro bias (%.3f %.3f %.3f) deg/s, halves differ by "
      "%.3f deg/s, std %.3f deg/s, accel norm %.4f g\n",
      bias_dps.x(), bias_dps.y(), bias_dps.z(), halves_dps,
      full->interval.gyro_std_radps.maxCoeff() / kDegToRad, g_norm);
  EXPECT_LT(halves_dps, 0.2);
  EXPECT_LT(bias_dps.cwiseAbs().maxCoeff(), 8.0);
  EXPECT_NEAR(g_norm, 1.0, 0.02);
}

TEST(RealImuTest, Mpu9250MovingSensorRejected) {
  const std::string path = std::string(AUTOPILOT_SOURCE_DIR) +
                           "/../shared/data/imu/mpu9250_furukawa_202006302250_int.csv";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared IMU data absent: " << path;
  const auto table = ParseCsv(ReadFile(path));
  ASSERT_TRUE(table.ok()) << table.status().ToString();
  // Sensor 1 is handled from 8.5 s on.
  const auto r = EstimateGyroBias(MpuSensor(*table, 1, 4250, table->rows.size()), {});
  ASSERT_FALSE(r.ok());
  std::printf("[ imu ] MPU9250 sensor 1 after 8.5 s: %s\n", r.status().message().c_str());
  EXPECT_NE(r.status().message().find("sensor not still"), std::string::npos);
}

// The x-io magnetometer (committed every-10th-sample copy of the Fusion example data; no
// magnetometer in the MPU9250 capture). The capture turns the sensor through a cap of the sphere
// only (63 % of the samples in one octant around the centre), which does not determine a soft-
// iron ellipsoid: the fit must say so rather than return the elongated ellipsoid the cap allows.
// Sanity figure: the hard-iron (sphere) correction lowers the norm's spread by at least 1.2x
// (2.06 -> 1.58 uT measured).
TEST(RealImuTest, XioMagnetometerHardIronAndEllipsoidCoverage) {
  const auto table = ParseCsv(ReadFile(std::string(AUTOPILOT_SOURCE_DIR) +
                                       "/tests/data/calib_imu/xio_fusion_mag_every10th.csv"));
  ASSERT_TRUE(table.ok()) << table.status().ToString();
  std::vector<Eigen::Vector3d> samples;
  for (const auto& row : table->rows) samples.emplace_back(row[1], row[2], row[3]);
  SphereFitter::Options sphere_options;
  sphere_options.loss = SphereFitter::Loss::kHuber;
  sphere_options.inlier_threshold_ut = 1000.0;
  auto sphere_fitter = SphereFitter::Create(sphere_options);
  ASSERT_TRUE(sphere_fitter.ok());
  const auto sphere = sphere_fitter->Fit(samples);
  ASSERT_TRUE(sphere.ok()) << sphere.status().ToString();
  std::vector<double> raw;
  std::vector<double> corrected;
  for (const auto& p : samples) {
    raw.push_back(p.norm());
    corrected.push_back((p - sphere->centre_ut).norm());
  }
  const auto std_of = [](const std::vector<double>& v) {
    double m = 0.0;
    double q = 0.0;
    for (double x : v) {
      m += x;
      q += x * x;
    }
    m /= static_cast<double>(v.size());
    return std::sqrt(q / static_cast<double>(v.size()) - m * m);
  };
  auto fitter = EllipsoidFitter::Create({});
  ASSERT_TRUE(fitter.ok());
  const auto ellipsoid = fitter->Fit(samples);
  std::printf(
      "[ imu ] x-io magnetometer, %zu samples: hard iron (%.2f %.2f %.2f) uT, field "
      "%.2f uT; norm std raw %.3f -> hard-iron corrected %.3f uT; ellipsoid: %s\n",
      samples.size(), sphere->centre_ut.x(), sphere->centre_ut.y(), sphere->centre_ut.z(),
      sphere->radius_ut, std_of(raw), std_of(corrected),
      ellipsoid.ok() ? "fitted" : ellipsoid.status().message().c_str());
  EXPECT_LT(std_of(corrected), std_of(raw) / 1.2);
  EXPECT_GT(sphere->radius_ut, 25.0);  // Earth's field: 25-65 uT
  EXPECT_LT(sphere->radius_ut, 65.0);
  ASSERT_FALSE(ellipsoid.ok());
  EXPECT_NE(ellipsoid.status().message().find("cover too little of the sphere"), std::string::npos);
}

TEST(CsvTableTest, SkipsMalformedLines) {
  const auto t = ParseCsv("a, b\n1, 2\nx, 3\n4\n5,6\r\n");
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->rows.size(), 2u);
  EXPECT_EQ(t->skipped_lines, 2);
  EXPECT_EQ(*t->Column("b"), 1);
  EXPECT_FALSE(t->Column("c").ok());
  EXPECT_FALSE(ParseCsv("only, words\n").ok());
}

}  // namespace
}  // namespace autopilot::calibration
