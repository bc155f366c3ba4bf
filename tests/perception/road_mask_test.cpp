#include "autopilot/perception/road_mask.hpp"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

namespace autopilot::perception {
namespace {

// CHW logits with a function per (class, row, column).
struct Logits {
  LogitsShape shape;
  std::vector<float> data;
  float& At(int c, int y, int x) {
    return data[static_cast<std::size_t>((c * shape.height + y) * shape.width + x)];
  }
};

Logits MakeLogits(int classes, int height, int width) {
  Logits l{{classes, height, width},
           std::vector<float>(static_cast<std::size_t>(classes * height * width), 0.0F)};
  // Varied logits: the softmax check is not a constant.
  for (int c = 0; c < classes; ++c) {
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) {
        l.At(c, y, x) = 0.3F * static_cast<float>((c + 2 * y + 3 * x) % 5) - 0.5F;
      }
    }
  }
  return l;
}

// Softmax by hand, in double: sum over road classes of exp(l_c) / sum_k exp(l_k).
double HandRoadProbability(Logits& l, const std::vector<int>& road, int y, int x) {
  double denominator = 0.0;
  for (int c = 0; c < l.shape.classes; ++c) denominator += std::exp(double{l.At(c, y, x)});
  double numerator = 0.0;
  for (int c : road) numerator += std::exp(double{l.At(c, y, x)});
  return numerator / denominator;
}

RoadMask MakeRoadMask(const std::vector<int>& road_classes, int threads = 1) {
  RoadMask::Options options;
  options.road_class_indices = road_classes;
  options.intra_op_threads = threads;
  auto road_mask = RoadMask::Create(options);
  EXPECT_TRUE(road_mask.ok()) << road_mask.status().ToString();
  return std::move(road_mask).value();
}

// 3 classes, 4 x 6 image; class 1 is road, boosted in rows 2..3 and columns 1..4.
Logits MakeRoadScene() {
  Logits l = MakeLogits(3, 4, 6);
  for (int y = 2; y < 4; ++y) {
    for (int x = 1; x < 5; ++x) l.At(1, y, x) += 2.5F;
  }
  return l;
}

TEST(RoadMaskTest, MaskIsExactAndProbabilityIsTheSoftmax) {
  Logits l = MakeRoadScene();
  const RoadMask road_mask = MakeRoadMask({1});
  const auto r = road_mask.Compute(l.data, l.shape, 6, 4);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->width, 6);
  ASSERT_EQ(r->height, 4);
  double road_sum = 0.0;
  int road_n = 0;
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 6; ++x) {
      const auto i = static_cast<std::size_t>(y * 6 + x);
      const bool road = y >= 2 && x >= 1 && x < 5;
      const double p = HandRoadProbability(l, {1}, y, x);
      ASSERT_EQ(p >= 0.5, road) << "the scene itself is wrong at " << y << "," << x;
      EXPECT_EQ(r->mask[i], road ? 1 : 0) << y << "," << x;
      EXPECT_NEAR(r->road_probability[i], p, 1e-6) << y << "," << x;
      if (road) {
        road_sum += p;
        ++road_n;
      }
    }
  }
  EXPECT_EQ(r->road_pixel_count, 8);
  EXPECT_NEAR(r->mean_road_confidence, road_sum / road_n, 1e-6);
}

TEST(RoadMaskTest, RoadClassesAddUpAndThresholdIsInclusive) {
  Logits l = MakeLogits(5, 2, 2);
  // Pixel (0, 0): classes 3 and 4 equal, the others impossible: p(3) = 0.5 exactly, road.
  l.At(0, 0, 0) = l.At(1, 0, 0) = l.At(2, 0, 0) = -std::numeric_limits<float>::infinity();
  l.At(3, 0, 0) = l.At(4, 0, 0) = 1.0F;
  // Pixel (0, 1): a NaN logit: probability 0, not road.
  l.At(2, 0, 1) = std::numeric_limits<float>::quiet_NaN();
  const auto road3 = MakeRoadMask({3}).Compute(l.data, l.shape, 2, 2);
  ASSERT_TRUE(road3.ok());
  EXPECT_EQ(road3->road_probability[0], 0.5F);
  EXPECT_EQ(road3->mask[0], 1);
  EXPECT_EQ(road3->road_probability[1], 0.0F);
  EXPECT_EQ(road3->mask[1], 0);

  const auto road34 = MakeRoadMask({3, 4}).Compute(l.data, l.shape, 2, 2);
  ASSERT_TRUE(road34.ok());
  EXPECT_FLOAT_EQ(road34->road_probability[0], 1.0F);
  for (int y = 1; y < 2; ++y) {
    for (int x = 0; x < 2; ++x) {
      EXPECT_NEAR(road34->road_probability[static_cast<std::size_t>(y * 2 + x)],
                  HandRoadProbability(l, {3, 4}, y, x), 1e-6);
    }
  }
}

// OpenCV's bilinear sampling: source coordinate (d + 0.5) * src / dst - 0.5, borders replicated.
double Bilinear(const std::vector<float>& src, int w, int h, double sx, double sy) {
  auto clampi = [](int v, int hi) { return std::clamp(v, 0, hi); };
  const int x0 = static_cast<int>(std::floor(sx));
  const int y0 = static_cast<int>(std::floor(sy));
  const double fx = sx - x0;
  const double fy = sy - y0;
  auto at = [&](int x, int y) {
    return double{src[static_cast<std::size_t>(clampi(y, h - 1) * w + clampi(x, w - 1))]};
  };
  return (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x0 + 1, y0)) +
         fy * ((1 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1));
}

TEST(RoadMaskTest, UpscaledMaskIsNearestAndProbabilityBilinear) {
  Logits l = MakeRoadScene();
  const RoadMask road_mask = MakeRoadMask({1});
  const auto same = road_mask.Compute(l.data, l.shape, 6, 4);
  const auto big = road_mask.Compute(l.data, l.shape, 12, 8);
  ASSERT_TRUE(same.ok() && big.ok());
  for (int y = 0; y < 8; ++y) {
    for (int x = 0; x < 12; ++x) {
      const auto i = static_cast<std::size_t>(y * 12 + x);
      EXPECT_EQ(big->mask[i], same->mask[static_cast<std::size_t>((y / 2) * 6 + x / 2)]);
      const double expected =
          Bilinear(same->road_probability, 6, 4, (x + 0.5) / 2.0 - 0.5, (y + 0.5) / 2.0 - 0.5);
      EXPECT_NEAR(big->road_probability[i], expected, 1e-5) << y << "," << x;
    }
  }
  EXPECT_EQ(big->road_pixel_count, 4 * same->road_pixel_count);
  EXPECT_FLOAT_EQ(big->mean_road_confidence, same->mean_road_confidence);
}

TEST(RoadMaskTest, DownscaledMaskSamplesPixelCentres) {
  // Road only at pixels (3i + 1, 3j + 1) of a 9 x 9 image: a 3 x 3 output samples exactly those.
  Logits l = MakeLogits(2, 9, 9);
  for (int y = 1; y < 9; y += 3) {
    for (int x = 1; x < 9; x += 3) l.At(0, y, x) += 5.0F;
  }
  const auto r = MakeRoadMask({0}).Compute(l.data, l.shape, 3, 3);
  ASSERT_TRUE(r.ok());
  for (uint8_t m : r->mask) EXPECT_EQ(m, 1);
  EXPECT_EQ(r->road_pixel_count, 9);
}

TEST(RoadMaskTest, NoRoadGivesZeroConfidence) {
  Logits l = MakeLogits(3, 4, 6);
  for (float& v : l.data) v = 0.0F;
  const auto r = MakeRoadMask({1}).Compute(l.data, l.shape, 3, 2);  // p = 1/3 everywhere
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->road_pixel_count, 0);
  EXPECT_EQ(r->mean_road_confidence, 0.0F);
  for (float p : r->road_probability) EXPECT_NEAR(p, 1.0 / 3.0, 1e-6);
}

TEST(RoadMaskTest, RefusesWrongInput) {
  Logits l = MakeRoadScene();
  const RoadMask road_mask = MakeRoadMask({1});
  std::vector<float> short_buffer(l.data.begin(), l.data.end() - 1);
  const auto wrong_size = road_mask.Compute(short_buffer, l.shape, 6, 4);
  ASSERT_FALSE(wrong_size.ok());
  EXPECT_EQ(wrong_size.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(wrong_size.status().message().find("71"), std::string::npos)
      << wrong_size.status().message();
  EXPECT_FALSE(road_mask.Compute(l.data, {2, 6, 5}, 6, 4).ok());  // 72 floats, 60 expected
  EXPECT_FALSE(road_mask.Compute(l.data, {0, 4, 6}, 6, 4).ok());
  EXPECT_FALSE(road_mask.Compute(l.data, l.shape, 0, 4).ok());
  EXPECT_FALSE(road_mask.Compute(l.data, l.shape, 6, 100000).ok());
  EXPECT_FALSE(MakeRoadMask({3}).Compute(l.data, l.shape, 6, 4).ok());  // 3 classes only
}

TEST(RoadMaskTest, OptionsValidate) {
  RoadMask::Options o;
  EXPECT_TRUE(o.Validate().ok());
  o.road_class_indices = {};
  EXPECT_FALSE(o.Validate().ok());
  o.road_class_indices = {3, 3};
  EXPECT_FALSE(o.Validate().ok());
  o.road_class_indices = {-1};
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.road_probability_threshold = 1.5F;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.intra_op_threads = 0;
  EXPECT_EQ(o.Validate().code(), core::StatusCode::kInvalidArgument);
  EXPECT_FALSE(RoadMask::Create(o).ok());
}

TEST(RoadMaskTest, SetsIntraOpThreadsOnTheCallingThread) {
  Logits l = MakeRoadScene();
  ASSERT_TRUE(MakeRoadMask({1}, 2).Compute(l.data, l.shape, 6, 4).ok());
  EXPECT_EQ(at::get_num_threads(), 2);
  ASSERT_TRUE(MakeRoadMask({1}, 1).Compute(l.data, l.shape, 6, 4).ok());
  EXPECT_EQ(at::get_num_threads(), 1);
  // A worker thread (the segmentation task's) gets the count it asks for.
  int worker_threads = 0;
  std::thread worker([&] {
    EXPECT_TRUE(MakeRoadMask({1}, 2).Compute(l.data, l.shape, 6, 4).ok());
    worker_threads = at::get_num_threads();
  });
  worker.join();
  EXPECT_EQ(worker_threads, 2);
}

}  // namespace
}  // namespace autopilot::perception
