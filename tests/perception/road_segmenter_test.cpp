// RoadSegmenter: the inference pipeline (resize, folded network, mask) against the plain
// network, timestamp passthrough, and the refusals of bad input.

#include "autopilot/perception/road_segmenter.hpp"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "enet_model.hpp"
#include "enet_training.hpp"

namespace autopilot::perception {
namespace {

class RoadSegmenterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::manual_seed(11);
    model_ = enet::Enet(enet::EnetOptions{2});
    {
      // Non-trivial running statistics, so folding has something to fold.
      torch::NoGradGuard no_grad;
      for (auto& b : model_->named_buffers()) {
        if (b.key().find("running_var") != std::string::npos) b.value().uniform_(0.5, 2.0);
        if (b.key().find("running_mean") != std::string::npos) b.value().uniform_(-0.2, 0.2);
      }
    }
    model_->eval();
    // One file per test: ctest runs the suite's tests as parallel processes, and one's
    // TearDown would remove the weights another is loading.
    path_ = (std::filesystem::temp_directory_path() /
             (std::string("road_segmenter_test_") +
              ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".pt"))
                .string();
    enet::SaveEnet(model_, path_);
  }
  void TearDown() override { std::filesystem::remove(path_); }

  static std::vector<uint8_t> Frame(int w, int h) {
    std::vector<uint8_t> rgb(static_cast<std::size_t>(w * h * 3));
    for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<uint8_t>((i * 37) % 251);
    return rgb;
  }

  enet::Enet model_{nullptr};
  std::string path_;
};

TEST_F(RoadSegmenterTest, MaskMatchesThePlainNetworkAndKeepsTheTimestamp) {
  for (bool channels_last : {false, true}) {
    RoadSegmenter::Options options;
    options.model_path = path_;
    options.input_width_px = 64;
    options.input_height_px = 48;
    options.intra_op_threads = 1;
    options.channels_last = channels_last;
    auto segmenter = RoadSegmenter::Create(options);
    ASSERT_TRUE(segmenter.ok()) << segmenter.status().ToString();
    EXPECT_EQ(segmenter.value().classes(), 2);

    // Frame at the network's size: no resize, so the mask is the plain model's argmax.
    const std::vector<uint8_t> rgb = Frame(64, 48);
    auto seg = segmenter.value().Segment({64, 48, rgb, 1234567});
    ASSERT_TRUE(seg.ok()) << seg.status().ToString();
    EXPECT_EQ(seg.value().sample_time_us, 1234567);
    ASSERT_EQ(seg.value().mask.size(), 64U * 48U);
    torch::NoGradGuard no_grad;
    const torch::Tensor logits = model_->forward(enet::NormalizeRgb(rgb.data(), 48, 64));
    const torch::Tensor margin = (logits[0][1] - logits[0][0]).contiguous();
    int compared = 0;
    int differ = 0;
    for (int64_t i = 0; i < margin.numel(); ++i) {
      const float m = margin.view(-1)[i].item<float>();
      if (std::abs(m) < 1e-4F) continue;  // a tie: folding may round either way
      ++compared;
      differ += (m > 0.0F) != (seg.value().mask[static_cast<std::size_t>(i)] == 1);
    }
    EXPECT_GT(compared, 3000);
    EXPECT_EQ(differ, 0) << "channels_last " << channels_last;
    int set = 0;
    for (uint8_t v : seg.value().mask) set += v;
    EXPECT_EQ(set, seg.value().road_pixel_count);
    if (set > 0) {
      EXPECT_GE(seg.value().mean_road_confidence, 0.5F);
      EXPECT_LE(seg.value().mean_road_confidence, 1.0F);
    }
  }
}

TEST_F(RoadSegmenterTest, ResizesToAndFromTheNetworkSize) {
  RoadSegmenter::Options options;
  options.model_path = path_;
  options.input_width_px = 64;
  options.input_height_px = 48;
  options.intra_op_threads = 1;
  auto segmenter = RoadSegmenter::Create(options);
  ASSERT_TRUE(segmenter.ok());
  const std::vector<uint8_t> rgb = Frame(101, 67);
  auto seg = segmenter.value().Segment({101, 67, rgb, -5});
  ASSERT_TRUE(seg.ok()) << seg.status().ToString();
  EXPECT_EQ(seg.value().width, 101);
  EXPECT_EQ(seg.value().height, 67);
  EXPECT_EQ(seg.value().mask.size(), 101U * 67U);
  EXPECT_EQ(seg.value().sample_time_us, -5);
}

TEST_F(RoadSegmenterTest, RefusesBadInput) {
  RoadSegmenter::Options options;
  options.model_path = path_;
  options.input_width_px = 64;
  options.input_height_px = 48;
  options.intra_op_threads = 1;
  auto segmenter = RoadSegmenter::Create(options);
  ASSERT_TRUE(segmenter.ok());
  const std::vector<uint8_t> rgb = Frame(10, 10);
  EXPECT_EQ(segmenter.value().Segment({10, 11, rgb, 0}).status().code(),
            core::StatusCode::kInvalidArgument);
  EXPECT_EQ(segmenter.value().Segment({0, 0, {}, 0}).status().code(),
            core::StatusCode::kInvalidArgument);

  RoadSegmenter::Options bad = options;
  bad.input_width_px = 60;
  EXPECT_EQ(RoadSegmenter::Create(bad).status().code(), core::StatusCode::kInvalidArgument);
  bad = options;
  bad.road_class_index = 2;  // the weights have 2 classes
  EXPECT_EQ(RoadSegmenter::Create(bad).status().code(), core::StatusCode::kInvalidArgument);
  bad = options;
  bad.model_path = "/nonexistent/enet_road.pt";
  EXPECT_EQ(RoadSegmenter::Create(bad).status().code(), core::StatusCode::kNotFound);
}

}  // namespace
}  // namespace autopilot::perception
