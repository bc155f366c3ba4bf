#include "autopilot/calibration/sphere_fit.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace autopilot::calibration {
namespace {

const Eigen::Vector3d kTrueCentreUt(12.0, -7.0, 30.0);
constexpr double kTrueRadiusUt = 48.0;
constexpr double kNoiseUt = 0.5;
constexpr int kNumSamples = 400;
constexpr int kNumOutliers = 20;  // 5 %.

// Samples spread uniformly over the sphere with Gaussian noise on each axis, and gross outliers
// (uniform in a 200 uT cube around the centre, as a motor switching on would give).
std::vector<Eigen::Vector3d> SphereSamples(int num_inliers, int num_outliers, std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(-100.0, 100.0);
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i < num_inliers; ++i) {
    const Eigen::Vector3d direction =
        Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    const Eigen::Vector3d noise(normal(rng), normal(rng), normal(rng));
    samples.push_back(kTrueCentreUt + kTrueRadiusUt * direction + kNoiseUt * noise);
  }
  for (int i = 0; i < num_outliers; ++i) {
    samples.push_back(kTrueCentreUt + Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng)));
  }
  std::shuffle(samples.begin(), samples.end(), rng);
  return samples;
}

SphereFitter MakeFitter(const SphereFitter::Options& options = {}) {
  auto fitter = SphereFitter::Create(options);
  EXPECT_TRUE(fitter.ok()) << fitter.status().ToString();
  return std::move(fitter).value();
}

class SphereFitLossTest : public ::testing::TestWithParam<SphereFitter::Loss> {};

// Tolerances: the centre's standard deviation from 380 inliers with 0.5 uT noise is about
// sqrt(3 * 0.5^2 / 380) = 0.044 uT per axis; 0.25 uT leaves room for the outliers' pull through
// the robust loss. The radius is determined about as well.
TEST_P(SphereFitLossTest, RecoversHardIronOffsetDespiteOutliers) {
  std::mt19937 rng(2024);
  const auto samples = SphereSamples(kNumSamples - kNumOutliers, kNumOutliers, rng);
  SphereFitter::Options options;
  options.loss = GetParam();
  options.loss_scale_ut = 1.5;

  const auto fit = MakeFitter(options).Fit(samples);

  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  const Eigen::Vector3d centre_error_ut = fit->centre_ut - kTrueCentreUt;
  const double radius_error_ut = fit->radius_ut - kTrueRadiusUt;
  const Eigen::Vector3d centre_sigma_ut = fit->centre_covariance_ut2.diagonal().cwiseSqrt();
  std::printf(
      "[ sphere ] loss %d: centre error (%.3f, %.3f, %.3f) uT, radius error %.3f uT, "
      "sigma (%.3f, %.3f, %.3f) uT, inlier rms %.3f uT, %d inliers, %d iterations\n",
      static_cast<int>(GetParam()), centre_error_ut.x(), centre_error_ut.y(), centre_error_ut.z(),
      radius_error_ut, centre_sigma_ut.x(), centre_sigma_ut.y(), centre_sigma_ut.z(),
      fit->inlier_rms_residual_ut, fit->num_inliers, fit->iterations);

  EXPECT_LT(centre_error_ut.cwiseAbs().maxCoeff(), 0.25);
  EXPECT_LT(std::abs(radius_error_ut), 0.25);
  EXPECT_EQ(fit->num_samples, kNumSamples);
  EXPECT_GT(fit->iterations, 0);
  // Isotropic 3D noise of 0.5 uT per axis gives a radial residual of about 0.5 uT.
  EXPECT_NEAR(fit->inlier_rms_residual_ut, kNoiseUt, 0.1);
  EXPECT_GT(fit->rms_residual_ut, fit->inlier_rms_residual_ut);  // Outliers count here.
  EXPECT_GE(fit->num_inliers, kNumSamples - kNumOutliers - 2);
  EXPECT_LE(fit->num_inliers, kNumSamples - kNumOutliers + 5);

  // The covariance agrees with the theory (3 sigma^2 / n per axis) within a factor of two, and
  // the error lies within four of its standard deviations.
  const double expected_sigma_ut = std::sqrt(3.0 * kNoiseUt * kNoiseUt / 380.0);
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(centre_sigma_ut(i), 0.5 * expected_sigma_ut);
    EXPECT_LT(centre_sigma_ut(i), 2.0 * expected_sigma_ut);
    EXPECT_LT(std::abs(centre_error_ut(i)), 4.0 * centre_sigma_ut(i));
  }
  EXPECT_LT((fit->centre_covariance_ut2 - fit->centre_covariance_ut2.transpose()).norm(), 1e-12);
}

INSTANTIATE_TEST_SUITE_P(RobustLosses, SphereFitLossTest,
                         ::testing::Values(SphereFitter::Loss::kHuber,
                                           SphereFitter::Loss::kCauchy));

TEST(SphereFitTest, PlainLeastSquaresIsPulledByOutliers) {
  // Shows that the robust loss is what keeps the tolerance above.
  std::mt19937 rng(2024);
  const auto samples = SphereSamples(kNumSamples - kNumOutliers, kNumOutliers, rng);
  SphereFitter::Options options;
  options.loss = SphereFitter::Loss::kTrivial;

  const auto fit = MakeFitter(options).Fit(samples);

  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  const double error_ut = std::max((fit->centre_ut - kTrueCentreUt).cwiseAbs().maxCoeff(),
                                   std::abs(fit->radius_ut - kTrueRadiusUt));
  std::printf("[ sphere ] plain least squares: worst error %.3f uT\n", error_ut);
  EXPECT_GT(error_ut, 0.25);
}

TEST(SphereFitTest, NoiseFreeSamplesFitExactly) {
  std::mt19937 rng(1);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i < 50; ++i) {
    samples.push_back(kTrueCentreUt +
                      kTrueRadiusUt *
                          Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized());
  }
  samples.emplace_back(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0);  // Dropped.

  const auto fit = MakeFitter().Fit(samples);

  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  EXPECT_LT((fit->centre_ut - kTrueCentreUt).norm(), 1e-6);
  EXPECT_NEAR(fit->radius_ut, kTrueRadiusUt, 1e-6);
  EXPECT_LT(fit->rms_residual_ut, 1e-6);
  EXPECT_EQ(fit->num_samples, 50);
}

TEST(SphereFitTest, PlanarSamplesAreRejected) {
  // A robot that only turned in yaw: the samples draw a horizontal circle.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, kNoiseUt);
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i < 200; ++i) {
    const double yaw_rad = 2.0 * 3.14159265358979 * i / 200.0;
    const Eigen::Vector3d on_circle(kTrueRadiusUt * std::cos(yaw_rad),
                                    kTrueRadiusUt * std::sin(yaw_rad), 0.0);
    const Eigen::Vector3d noise_ut(noise(rng), noise(rng), noise(rng));
    samples.push_back(kTrueCentreUt + on_circle + noise_ut);
  }

  const auto fit = MakeFitter().Fit(samples);

  ASSERT_FALSE(fit.ok());
  EXPECT_EQ(fit.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(fit.status().message().find("plane"), std::string::npos) << fit.status().message();
}

TEST(SphereFitTest, CollinearSamplesAreRejected) {
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i < 100; ++i) {
    samples.push_back(kTrueCentreUt + Eigen::Vector3d(1.0, 2.0, -1.0) * i);
  }

  const auto fit = MakeFitter().Fit(samples);

  ASSERT_FALSE(fit.ok());
  EXPECT_NE(fit.status().message().find("line"), std::string::npos) << fit.status().message();
}

TEST(SphereFitTest, TooFewSamplesAreRejected) {
  std::mt19937 rng(4);
  const auto samples = SphereSamples(10, 0, rng);
  SphereFitter::Options options;
  options.min_samples = 20;

  const auto fit = MakeFitter(options).Fit(samples);

  ASSERT_FALSE(fit.ok());
  EXPECT_NE(fit.status().message().find("too few samples: 10"), std::string::npos)
      << fit.status().message();
  EXPECT_FALSE(MakeFitter().Fit({}).ok());
}

TEST(SphereFitTest, ValidateRejectsBadOptions) {
  EXPECT_TRUE(SphereFitter::Options{}.Validate().ok());

  SphereFitter::Options bad_scale;
  bad_scale.loss_scale_ut = -1.0;
  const core::Status status = bad_scale.Validate();
  EXPECT_EQ(status.code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("loss_scale_ut"), std::string::npos) << status.message();
  EXPECT_FALSE(SphereFitter::Create(bad_scale).ok());

  SphereFitter::Options bad_min_samples;
  bad_min_samples.min_samples = 3;
  EXPECT_FALSE(bad_min_samples.Validate().ok());

  SphereFitter::Options bad_ratio;
  bad_ratio.min_spread_ratio = 1.0;
  EXPECT_FALSE(bad_ratio.Validate().ok());
}

}  // namespace
}  // namespace autopilot::calibration
