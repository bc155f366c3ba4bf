// The viewers' pictures of a camera frame: a JPEG that decodes back to the frame (within JPEG's
// loss), and the road mask tinting exactly the masked pixels.

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "autopilot/perception/camera_jpeg.hpp"

namespace autopilot::perception {
namespace {

// A 64x48 frame: red on the left half, blue on the right, RGB.
std::vector<std::uint8_t> Frame(int width, int height) {
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(width * height * 3));
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      std::uint8_t* p = &rgb[static_cast<std::size_t>((v * width + u) * 3)];
      p[0] = u < width / 2 ? 200 : 10;
      p[1] = 40;
      p[2] = u < width / 2 ? 10 : 200;
    }
  }
  return rgb;
}

TEST(CameraJpegTest, DecodesBackToTheFrame) {
  const std::vector<std::uint8_t> rgb = Frame(64, 48);
  const std::vector<std::uint8_t> jpeg = EncodeJpeg(64, 48, rgb, 90);
  ASSERT_GT(jpeg.size(), 4U);
  EXPECT_EQ(jpeg[0], 0xFF);
  EXPECT_EQ(jpeg[1], 0xD8);
  const cv::Mat bgr = cv::imdecode(jpeg, cv::IMREAD_COLOR);
  ASSERT_EQ(bgr.cols, 64);
  ASSERT_EQ(bgr.rows, 48);
  const cv::Vec3b left = bgr.at<cv::Vec3b>(24, 8), right = bgr.at<cv::Vec3b>(24, 56);
  EXPECT_NEAR(left[2], 200, 12);  // red, in BGR's third place
  EXPECT_NEAR(left[0], 10, 12);
  EXPECT_NEAR(right[0], 200, 12);
  EXPECT_NEAR(right[2], 10, 12);
}

TEST(CameraJpegTest, RefusesSizesThatDoNotMatch) {
  EXPECT_TRUE(EncodeJpeg(64, 48, Frame(64, 47)).empty());
  EXPECT_TRUE(EncodeJpeg(0, 48, std::vector<std::uint8_t>()).empty());
}

TEST(CameraJpegTest, TintsTheRoadPixelsOnly) {
  const std::vector<std::uint8_t> rgb = Frame(4, 2);
  const std::vector<std::uint8_t> mask = {0, 1, 0, 0, 0, 0, 0, 1};
  const std::vector<std::uint8_t> out = TintRoad(4, 2, rgb, mask);
  ASSERT_EQ(out.size(), rgb.size());
  for (std::size_t i = 0; i < mask.size(); ++i) {
    const std::uint8_t* a = &rgb[3 * i];
    const std::uint8_t* b = &out[3 * i];
    if (mask[i] == 0) {
      EXPECT_EQ(a[0], b[0]);
      EXPECT_EQ(a[1], b[1]);
      EXPECT_EQ(a[2], b[2]);
    } else {
      EXPECT_EQ(b[0], a[0] / 2);
      EXPECT_EQ(b[1], (a[1] + 255) / 2);
      EXPECT_EQ(b[2], a[2] / 2);
    }
  }
  const std::vector<std::uint8_t> short_mask = {0, 1};
  EXPECT_EQ(TintRoad(4, 2, rgb, short_mask), rgb);  // a mask of another size: unchanged
}

}  // namespace
}  // namespace autopilot::perception
