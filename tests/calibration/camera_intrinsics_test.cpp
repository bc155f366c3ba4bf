#include "autopilot/calibration/camera_intrinsics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <utility>
#include <vector>

#include "synthetic_board.hpp"

namespace autopilot::calibration {
namespace {

using testing::BoardGeometry;
using testing::BoardRenderer;
using testing::Pose;

// An Orbbec Astra-like RGB camera (640 x 480, ~60 deg horizontal FOV) with a visible barrel
// distortion.
CameraIntrinsics TrueCamera() {
  CameraIntrinsics k;
  k.width_px = 640;
  k.height_px = 480;
  k.fx_px = 540.0;
  k.fy_px = 536.0;
  k.cx_px = 322.5;
  k.cy_px = 236.0;
  k.k1 = -0.21;
  k.k2 = 0.06;
  k.p1 = 0.0012;
  k.p2 = -0.0008;
  k.k3 = 0.0;
  return k;
}

CameraCalibrator MakeCalibrator() {
  CameraCalibrator::Options options;
  options.board_inner_cols = 9;
  options.board_inner_rows = 6;
  options.square_size_m = 0.04;
  auto c = CameraCalibrator::Create(options);
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return std::move(c).value();
}

std::vector<Pose> VisiblePoses(const BoardRenderer& renderer, const BoardGeometry& board, int count,
                               std::mt19937& rng) {
  std::vector<Pose> poses;
  while (static_cast<int>(poses.size()) < count) {
    const Pose p = testing::RandomBoardPose(board, 0.55, 0.9, 0.6, rng);
    if (renderer.FullyVisible(p, 12.0)) poses.push_back(p);
  }
  return poses;
}

// Largest distance, px, between the true and the estimated camera's projections of rays over
// the part of the image the boards covered (a measure of the whole model that is insensitive
// to the k2/k3 trade-off).
double MaxMappingErrorPx(const CameraIntrinsics& truth, const CameraIntrinsics& est,
                         const std::vector<cv::Point2f>& hull) {
  const cv::Mat k_true =
      (cv::Mat_<double>(3, 3) << truth.fx_px, 0, truth.cx_px, 0, truth.fy_px, truth.cy_px, 0, 0, 1);
  const cv::Mat d_true =
      (cv::Mat_<double>(5, 1) << truth.k1, truth.k2, truth.p1, truth.p2, truth.k3);
  const cv::Mat k_est =
      (cv::Mat_<double>(3, 3) << est.fx_px, 0, est.cx_px, 0, est.fy_px, est.cy_px, 0, 0, 1);
  const cv::Mat d_est = (cv::Mat_<double>(5, 1) << est.k1, est.k2, est.p1, est.p2, est.k3);
  std::vector<cv::Point2f> pixels;
  for (int v = 20; v < truth.height_px - 20; v += 20) {
    for (int u = 20; u < truth.width_px - 20; u += 20) {
      const cv::Point2f p(static_cast<float>(u), static_cast<float>(v));
      if (cv::pointPolygonTest(hull, p, false) >= 0) pixels.push_back(p);
    }
  }
  std::vector<cv::Point2f> rays;
  cv::undistortPoints(pixels, rays, k_true, d_true, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 40, 1e-9));
  std::vector<cv::Point3f> points;
  for (const auto& r : rays) points.emplace_back(r.x, r.y, 1.0f);
  std::vector<cv::Point2f> reprojected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k_est, d_est, reprojected);
  double worst = 0.0;
  for (size_t i = 0; i < pixels.size(); ++i) {
    worst = std::max(worst, static_cast<double>(cv::norm(reprojected[i] - pixels[i])));
  }
  return worst;
}

class CameraIntrinsicsTest : public ::testing::Test {
 protected:
  // The renderer's per-pixel rays are computed once for the suite.
  static void SetUpTestSuite() {
    shared_renderer_ = new BoardRenderer(TrueCamera(), BoardGeometry{});
  }
  static void TearDownTestSuite() {
    delete shared_renderer_;
    shared_renderer_ = nullptr;
  }
  BoardGeometry board_;
  const BoardRenderer& renderer_ = *shared_renderer_;
  static BoardRenderer* shared_renderer_;
};
BoardRenderer* CameraIntrinsicsTest::shared_renderer_ = nullptr;

// 14 views, 2 grey levels of noise. Tolerances: focal lengths within 0.5 %, principal point
// within 2 px, k1 within 0.02, k2 within 0.03 (k3 held at its true 0), p1/p2 within 1e-3, the whole
// model within 0.5 px over the image, reprojection RMS below 0.15 px per view (sub-pixel corners on
// clean renders reach ~0.05).
TEST_F(CameraIntrinsicsTest, RecoversKnownCameraFromSyntheticViews) {
  std::mt19937 rng(7);
  std::vector<GrayImage> images;
  for (const Pose& p : VisiblePoses(renderer_, board_, 14, rng)) {
    images.push_back(renderer_.Render(p, 2.0, 0.0, rng));
  }
  const auto result = MakeCalibrator().Calibrate(images);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  const CameraIntrinsics truth = TrueCamera();
  const CameraIntrinsics& k = result->intrinsics;
  std::vector<cv::Point2f> corners;
  for (const auto& r : result->images) {
    for (const auto& c : r.detection.corners_px) {
      corners.emplace_back(static_cast<float>(c[0]), static_cast<float>(c[1]));
    }
  }
  std::vector<cv::Point2f> hull;
  cv::convexHull(corners, hull);
  const double hull_fraction = cv::contourArea(hull) / (640.0 * 480.0);
  const double mapping_px = MaxMappingErrorPx(truth, k, hull);
  std::printf(
      "[ camera ] %d/%zu views, rms %.3f px: fx %.2f (%.2f) fy %.2f (%.2f) cx %.2f (%.2f) "
      "cy %.2f (%.2f) k1 %.4f (%.4f) k2 %.4f (%.4f) p1 %.5f p2 %.5f k3 %.4f; worst mapping "
      "error %.3f px over the %.0f %% of the image the boards covered\n",
      result->num_accepted, images.size(), result->rms_reprojection_px, k.fx_px, truth.fx_px,
      k.fy_px, truth.fy_px, k.cx_px, truth.cx_px, k.cy_px, truth.cy_px, k.k1, truth.k1, k.k2,
      truth.k2, k.p1, k.p2, k.k3, mapping_px, 100.0 * hull_fraction);
  EXPECT_GT(hull_fraction, 0.35);
  EXPECT_EQ(result->num_accepted, 14);
  EXPECT_EQ(k.width_px, 640);
  EXPECT_EQ(k.height_px, 480);
  EXPECT_NEAR(k.fx_px, truth.fx_px, 0.005 * truth.fx_px);
  EXPECT_NEAR(k.fy_px, truth.fy_px, 0.005 * truth.fy_px);
  EXPECT_NEAR(k.cx_px, truth.cx_px, 2.0);
  EXPECT_NEAR(k.cy_px, truth.cy_px, 2.0);
  EXPECT_NEAR(k.k1, truth.k1, 0.02);
  EXPECT_NEAR(k.k2, truth.k2, 0.03);
  EXPECT_NEAR(k.p1, truth.p1, 1e-3);
  EXPECT_NEAR(k.p2, truth.p2, 1e-3);
  EXPECT_EQ(k.skew_px, 0.0);
  EXPECT_LT(mapping_px, 0.5);
  for (const auto& r : result->images) {
    EXPECT_TRUE(r.detection.accepted) << r.index << ": " << r.detection.reason;
    EXPECT_LT(r.rms_reprojection_px, 0.15) << r.index;
    EXPECT_GT(r.rms_reprojection_px, 0.0) << r.index;
  }
}

// A sensor with 3 px of skew: the Ceres refinement recovers it within 0.5 px (the skew-free
// OpenCV fit alone cannot), with the focal lengths still within 0.5 %.
TEST(CameraSkewTest, RefinementRecoversSkew) {
  CameraIntrinsics truth = TrueCamera();
  truth.skew_px = 3.0;
  const BoardGeometry board;
  const BoardRenderer renderer(truth, board);
  std::mt19937 rng(19);
  std::vector<GrayImage> images;
  for (const Pose& p : VisiblePoses(renderer, board, 12, rng)) {
    images.push_back(renderer.Render(p, 2.0, 0.0, rng));
  }
  CameraCalibrator::Options options;
  options.square_size_m = board.square_size_m;
  options.estimate_skew = true;
  auto with_skew = CameraCalibrator::Create(options);
  options.estimate_skew = false;
  auto without = CameraCalibrator::Create(options);
  ASSERT_TRUE(with_skew.ok() && without.ok());
  const auto r = with_skew->Calibrate(images);
  const auto r0 = without->Calibrate(images);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r0.ok()) << r0.status().ToString();
  std::printf(
      "[ camera ] skew 3.00 px: estimated %.3f px (rms %.3f px; without skew rms %.3f "
      "px), fx %.2f fy %.2f cx %.2f cy %.2f\n",
      r->intrinsics.skew_px, r->rms_reprojection_px, r0->rms_reprojection_px, r->intrinsics.fx_px,
      r->intrinsics.fy_px, r->intrinsics.cx_px, r->intrinsics.cy_px);
  EXPECT_NEAR(r->intrinsics.skew_px, 3.0, 0.5);
  EXPECT_EQ(r0->intrinsics.skew_px, 0.0);
  EXPECT_NEAR(r->intrinsics.fx_px, truth.fx_px, 0.005 * truth.fx_px);
  EXPECT_NEAR(r->intrinsics.fy_px, truth.fy_px, 0.005 * truth.fy_px);
  EXPECT_LT(r->rms_reprojection_px, r0->rms_reprojection_px);
}

TEST_F(CameraIntrinsicsTest, RejectsBlurredBoardWithReason) {
  std::mt19937 rng(11);
  const Pose pose = VisiblePoses(renderer_, board_, 1, rng).front();
  const CameraCalibrator calibrator = MakeCalibrator();
  const CheckerboardDetection sharp = calibrator.Detect(renderer_.Render(pose, 2.0, 0.0, rng));
  const CheckerboardDetection blurred = calibrator.Detect(renderer_.Render(pose, 2.0, 2.5, rng));
  std::printf("[ camera ] edge width sharp %.2f px, blurred %.2f px: %s\n", sharp.edge_width_px,
              blurred.edge_width_px, blurred.reason.c_str());
  EXPECT_TRUE(sharp.accepted) << sharp.reason;
  EXPECT_FALSE(blurred.accepted);
  EXPECT_NE(blurred.reason.find("blurred"), std::string::npos) << blurred.reason;
}

TEST_F(CameraIntrinsicsTest, RejectsPartialBoardWithReason) {
  // The board shifted so that its right part leaves the image.
  std::mt19937 rng(5);
  Pose pose = VisiblePoses(renderer_, board_, 1, rng).front();
  pose.translation_m[0] += 0.45;
  ASSERT_FALSE(renderer_.FullyVisible(pose, 0.0));
  const CheckerboardDetection d = MakeCalibrator().Detect(renderer_.Render(pose, 2.0, 0.0, rng));
  std::printf("[ camera ] partial board: %s\n", d.reason.c_str());
  EXPECT_FALSE(d.accepted);
  EXPECT_TRUE(d.reason.find("not found") != std::string::npos ||
              d.reason.find("partial") != std::string::npos)
      << d.reason;
}

TEST_F(CameraIntrinsicsTest, TooFewViewsFailWithEveryReason) {
  std::mt19937 rng(3);
  std::vector<GrayImage> images;
  for (const Pose& p : VisiblePoses(renderer_, board_, 3, rng)) {
    images.push_back(renderer_.Render(p, 2.0, 0.0, rng));
  }
  images.push_back(GrayImage{});  // an unreadable file becomes an invalid image
  const auto result = MakeCalibrator().Calibrate(images);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("only 3 of 4 views accepted"), std::string::npos)
      << result.status().ToString();
  EXPECT_NE(result.status().message().find("invalid image"), std::string::npos);
}

TEST(CameraCalibratorOptionsTest, RejectsBadOptions) {
  CameraCalibrator::Options o;
  o.board_inner_cols = 6;
  o.board_inner_rows = 6;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.square_size_m = 0.0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.min_views = 2;
  EXPECT_FALSE(CameraCalibrator::Create(o).ok());
  EXPECT_TRUE(CameraCalibrator::Options{}.Validate().ok());
}

}  // namespace
}  // namespace autopilot::calibration
