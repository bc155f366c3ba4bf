// RoadSegmenter: the inference pipeline (resize, folded network, mask) against the plain
// network, timestamp passthrough, and the refusals of bad input.

#include "autopilot/perception/road_segmenter.hpp"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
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

  // The test weights at a 64x48 input on one thread.
  RoadSegmenter::Options SmallOptions() const {
    RoadSegmenter::Options options;
    options.model_path = path_;
    options.input_width_px = 64;
    options.input_height_px = 48;
    options.intra_op_threads = 1;
    return options;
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
  RoadSegmenter::Options options = SmallOptions();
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

// What the frame itself shows: a textured frame is usable; a flat one (a covered lens, the sky)
// has no texture, a white one (the sensor saturated) is all clipped, and neither is usable. The
// network's certainty is in [0, 1] either way.
TEST_F(RoadSegmenterTest, FlagsFramesItCannotRead) {
  RoadSegmenter::Options options = SmallOptions();
  auto segmenter = RoadSegmenter::Create(options);
  ASSERT_TRUE(segmenter.ok());
  const std::vector<uint8_t> textured = Frame(64, 48);
  const std::vector<uint8_t> flat(64 * 48 * 3, 90);
  const std::vector<uint8_t> white(64 * 48 * 3, 255);
  auto a = segmenter.value().Segment({64, 48, textured, 0});
  auto b = segmenter.value().Segment({64, 48, flat, 0});
  auto c = segmenter.value().Segment({64, 48, white, 0});
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_TRUE(a.value().usable) << "texture " << a.value().texture;
  EXPECT_GT(a.value().texture, 10.0F);
  EXPECT_LT(a.value().clipped_fraction, 0.2F);
  EXPECT_FALSE(b.value().usable);
  EXPECT_FLOAT_EQ(b.value().texture, 0.0F);
  EXPECT_FLOAT_EQ(b.value().clipped_fraction, 0.0F);
  EXPECT_FALSE(c.value().usable);
  EXPECT_FLOAT_EQ(c.value().clipped_fraction, 1.0F);
  for (const auto* seg : {&a.value(), &b.value(), &c.value()}) {
    EXPECT_GE(seg->certainty, 0.0F);
    EXPECT_LE(seg->certainty, 1.0F);
  }
  // Both checks off: everything is usable.
  options.min_texture = 0.0F;
  options.max_clipped_fraction = 1.0F;
  auto all = RoadSegmenter::Create(options);
  ASSERT_TRUE(all.ok());
  EXPECT_TRUE(all.value().Segment({64, 48, flat, 0}).value().usable);
  EXPECT_TRUE(all.value().Segment({64, 48, white, 0}).value().usable);
}

// The weights file names its road class: a 3-class network saved with road = 2 segments road
// from channel 2 unless told otherwise; a file that does not say (an older road / not-road
// one) is road = 1.
TEST_F(RoadSegmenterTest, TakesTheRoadClassTheWeightsName) {
  RoadSegmenter::Options options = SmallOptions();
  auto two = RoadSegmenter::Create(options);
  ASSERT_TRUE(two.ok());
  EXPECT_EQ(two.value().options().road_class_index, 1);
  enet::Enet three(enet::EnetOptions{3});
  const std::string path = path_ + ".three.pt";
  enet::SaveEnet(three, path, 2);
  options.model_path = path;
  auto named = RoadSegmenter::Create(options);
  ASSERT_TRUE(named.ok()) << named.status().ToString();
  EXPECT_EQ(named.value().options().road_class_index, 2);
  options.road_class_index = 0;
  auto told = RoadSegmenter::Create(options);
  ASSERT_TRUE(told.ok());
  EXPECT_EQ(told.value().options().road_class_index, 0);
  EXPECT_THROW(enet::SaveEnet(three, path, 3), std::invalid_argument);
  std::filesystem::remove(path);
}

TEST_F(RoadSegmenterTest, RefusesBadInput) {
  RoadSegmenter::Options options = SmallOptions();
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
  bad.max_clipped_fraction = 1.5F;
  EXPECT_EQ(RoadSegmenter::Create(bad).status().code(), core::StatusCode::kInvalidArgument);
  bad = options;
  bad.model_path = "/nonexistent/enet_road.pt";
  EXPECT_EQ(RoadSegmenter::Create(bad).status().code(), core::StatusCode::kNotFound);
  // A file that is not weights: one line naming it (libtorch's backtrace left out).
  const std::string garbage = ::testing::TempDir() + "/not_weights.pt";
  std::ofstream(garbage) << "not a zip archive";
  bad.model_path = garbage;
  const core::Status s = RoadSegmenter::Create(bad).status();
  EXPECT_EQ(s.code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find(garbage), std::string::npos) << s.message();
  EXPECT_EQ(s.message().find('\n'), std::string::npos) << s.message();
}

}  // namespace
}  // namespace autopilot::perception
