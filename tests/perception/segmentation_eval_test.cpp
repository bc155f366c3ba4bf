// EvalRoadSegmentation: scoring against labels made from the segmenter's own output (IoU 1,
// then 0 for the inverted labels), skipped pairs, the last output line; and the shipped
// weights on CamVid val frames when ../shared/data is present.

#include "autopilot/perception/segmentation_eval.hpp"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "enet_model.hpp"
#include "enet_training.hpp"

namespace autopilot::perception {
namespace {

namespace fs = std::filesystem;

// Road IoU floor of the shipped weights on the first 6 CamVid val frames: they score 0.965
// (models/README.md); a retrained model must stay within 0.06 of that.
constexpr double kShippedIouFloor = 0.90;

std::string LastLine(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::string last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

class SegmentationEvalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // One folder per test: ctest runs this fixture's tests as parallel processes.
    root_ = fs::temp_directory_path() /
            (std::string("segmentation_eval_test_") +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_ / "images");
    fs::create_directories(root_ / "labels");
    torch::manual_seed(5);
    enet::Enet model(enet::EnetOptions{2});
    model->eval();
    model_path_ = (root_ / "enet.pt").string();
    enet::SaveEnet(model, model_path_);
  }
  void TearDown() override { fs::remove_all(root_); }

  RoadSegmenter::Options SegmenterOptions() const {
    RoadSegmenter::Options o;
    o.model_path = model_path_;
    o.input_width_px = 64;
    o.input_height_px = 48;
    o.intra_op_threads = 1;
    return o;
  }

  fs::path root_;
  std::string model_path_;
};

TEST_F(SegmentationEvalTest, ScoresAgainstLabelsAndSkipsBadPairs) {
  std::vector<cv::Mat> frames;
  for (int k = 0; k < 2; ++k) {
    cv::Mat bgr(72, 96, CV_8UC3);
    cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(255));
    frames.push_back(bgr);
  }
  // An untrained model's road probabilities sit near one value: pick the threshold that makes
  // a fifth to four fifths of the first frame road, so both classes are scored.
  RoadSegmenter::Options seg_options = SegmenterOptions();
  {
    cv::Mat rgb;
    cv::cvtColor(frames[0], rgb, cv::COLOR_BGR2RGB);
    const std::span<const uint8_t> bytes(rgb.ptr<uint8_t>(), rgb.total() * 3);
    bool found = false;
    for (float t = 0.70F; t > 0.05F && !found; t -= 0.01F) {
      seg_options.road_probability_threshold = t;
      auto probe = RoadSegmenter::Create(seg_options);
      ASSERT_TRUE(probe.ok());
      const int n = probe.value().Segment({96, 72, bytes, 0}).value().road_pixel_count;
      found = n > 96 * 72 / 5 && n < 96 * 72 * 4 / 5;
    }
    ASSERT_TRUE(found);
  }
  auto segmenter = RoadSegmenter::Create(seg_options);
  ASSERT_TRUE(segmenter.ok()) << segmenter.status().ToString();
  long long road_pixels = 0;
  // Two frames whose labels are the segmenter's own masks (road 3, else 0, a void strip).
  for (int k = 0; k < 2; ++k) {
    const cv::Mat& bgr = frames[static_cast<std::size_t>(k)];
    const std::string name = "frame" + std::to_string(k) + ".png";
    ASSERT_TRUE(cv::imwrite((root_ / "images" / name).string(), bgr));
    const cv::Mat rgb = cv::imread((root_ / "images" / name).string(), cv::IMREAD_COLOR);
    cv::Mat rgb_swapped;
    cv::cvtColor(rgb, rgb_swapped, cv::COLOR_BGR2RGB);
    auto seg = segmenter.value().Segment(
        {96, 72, std::span<const uint8_t>(rgb_swapped.ptr<uint8_t>(), rgb_swapped.total() * 3), 0});
    ASSERT_TRUE(seg.ok());
    cv::Mat label(72, 96, CV_8UC1);
    for (int i = 0; i < 72 * 96; ++i) {
      label.data[i] = seg.value().mask[static_cast<std::size_t>(i)] ? 3 : 0;
    }
    label.row(0).setTo(11);  // void: not scored
    for (int c = 0; c < 96; ++c) road_pixels -= seg.value().mask[static_cast<std::size_t>(c)];
    road_pixels += seg.value().road_pixel_count;
    ASSERT_TRUE(cv::imwrite((root_ / "labels" / name).string(), label));
  }
  ASSERT_GT(road_pixels, 100) << "the random model should call some pixels road";
  // A frame without a label: counted as skipped.
  cv::Mat extra(72, 96, CV_8UC3, cv::Scalar(10, 20, 30));
  ASSERT_TRUE(cv::imwrite((root_ / "images" / "nolabel.png").string(), extra));

  EvalSegmentationOptions options;
  options.images_dir = (root_ / "images").string();
  options.labels_dir = (root_ / "labels").string();
  options.segmenter = seg_options;
  std::ostringstream out;
  auto result = EvalRoadSegmentation(options, out);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result.value().frames, 2);
  EXPECT_EQ(result.value().skipped, 1);
  EXPECT_EQ(result.value().score.true_positive, road_pixels);
  EXPECT_EQ(result.value().score.false_positive, 0);
  EXPECT_EQ(result.value().score.false_negative, 0);
  EXPECT_DOUBLE_EQ(result.value().score.Iou(), 1.0);
  EXPECT_GT(result.value().fps, 0.0);
  const std::string last = LastLine(out.str());
  EXPECT_EQ(last.rfind("road_iou=1.0000 fps=", 0), 0U) << last;
  // Each frame is a drive of its own here (no '_' in the names), scored on its own too.
  ASSERT_EQ(result.value().drives.size(), 2U);
  for (const auto& [name, drive] : result.value().drives) {
    EXPECT_EQ(drive.frames, 1) << name;
    EXPECT_DOUBLE_EQ(drive.score.Iou(), 1.0) << name;
  }
  EXPECT_NE(out.str().find("drive frame1: frames 1 iou 1.0000"), std::string::npos) << out.str();

  // Only the drives asked for.
  options.drives = {"frame1"};
  auto one = EvalRoadSegmentation(options, out);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one.value().frames, 1);
  ASSERT_EQ(one.value().drives.size(), 1U);
  EXPECT_EQ(one.value().drives.begin()->first, "frame1");
  options.drives = {"no such drive"};
  EXPECT_EQ(EvalRoadSegmentation(options, out).status().code(), core::StatusCode::kNotFound);
  options.drives.clear();

  // The random frames are all texture, so none is flagged; each is degraded five ways, and the
  // covered lens leaves nothing to read. (Noise is no street: the other ways are checked on
  // CamVid's frames below.)
  options.degradations = true;
  auto degraded = EvalRoadSegmentation(options, out);
  ASSERT_TRUE(degraded.ok()) << degraded.status().ToString();
  EXPECT_EQ(degraded.value().clean.flagged, 0);
  ASSERT_EQ(degraded.value().degraded.size(), 5U);
  for (const auto& [way, stats] : degraded.value().degraded) {
    EXPECT_EQ(stats.values.size(), 2U) << way;
  }
  EXPECT_EQ(degraded.value().degraded.at("lens_covered").flagged, 2);
  EXPECT_NE(out.str().find("unusable lens_covered: 2 of 2 (100.0 %)"), std::string::npos)
      << out.str();
  options.degradations = false;

  // Calling the other class road: every road pixel is missed, every other one is a false alarm.
  options.road_class = 0;
  auto inverted = EvalRoadSegmentation(options, out);
  ASSERT_TRUE(inverted.ok());
  EXPECT_EQ(inverted.value().score.true_positive, 0);
  EXPECT_EQ(inverted.value().score.false_positive, road_pixels);
  EXPECT_DOUBLE_EQ(inverted.value().score.Iou(), 0.0);
}

TEST(DriveOfTest, IsTheFileNameUpToTheFirstUnderscore) {
  EXPECT_EQ(DriveOf("0001TP_006690.png"), "0001TP");
  EXPECT_EQ(DriveOf("../shared/data/camvid/val/0016E5_07959.png"), "0016E5");
  EXPECT_EQ(DriveOf("campus_000123_left.png"), "campus");
  EXPECT_EQ(DriveOf("frame0.png"), "frame0");
  EXPECT_EQ(DriveOf("noext"), "noext");
}

TEST_F(SegmentationEvalTest, RefusesMissingFoldersAndModels) {
  EvalSegmentationOptions options;
  options.images_dir = (root_ / "nothing").string();
  options.labels_dir = (root_ / "labels").string();
  options.segmenter = SegmenterOptions();
  std::ostringstream out;
  EXPECT_EQ(EvalRoadSegmentation(options, out).status().code(), core::StatusCode::kNotFound);
  options.images_dir = (root_ / "images").string();
  EXPECT_EQ(EvalRoadSegmentation(options, out).status().code(), core::StatusCode::kNotFound)
      << "an empty folder has no frames";
  options.segmenter.model_path = (root_ / "missing.pt").string();
  EXPECT_EQ(EvalRoadSegmentation(options, out).status().code(), core::StatusCode::kNotFound);
  EXPECT_FALSE(WriteRoadOverlay(SegmenterOptions(), (root_ / "none.png").string(),
                                (root_ / "out.png").string(), out)
                   .ok());
}

TEST_F(SegmentationEvalTest, WritesAnOverlay) {
  cv::Mat bgr(48, 64, CV_8UC3, cv::Scalar(40, 80, 120));
  const std::string in = (root_ / "in.png").string();
  const std::string out_path = (root_ / "overlay.png").string();
  ASSERT_TRUE(cv::imwrite(in, bgr));
  std::ostringstream out;
  const core::Status s = WriteRoadOverlay(SegmenterOptions(), in, out_path, out);
  ASSERT_TRUE(s.ok()) << s.ToString();
  const cv::Mat overlay = cv::imread(out_path, cv::IMREAD_COLOR);
  ASSERT_EQ(overlay.size(), bgr.size());
}

// The shipped weights on the first CamVid val frames (sorted by name), at the default input size.
TEST(ShippedModelTest, CamvidValRoadIouAboveFloor) {
  const fs::path data = fs::path(AUTOPILOT_SOURCE_DIR) / ".." / "shared" / "data" / "camvid";
  const fs::path model = fs::path(AUTOPILOT_SOURCE_DIR) / "models" / "enet_road.pt";
  if (!fs::is_directory(data / "val") || !fs::is_directory(data / "valannot")) {
    GTEST_SKIP() << "CamVid not found under " << data << " (../shared/data is optional)";
  }
  ASSERT_TRUE(fs::exists(model)) << model << " is shipped in the repository";
  EvalSegmentationOptions options;
  options.images_dir = (data / "val").string();
  options.labels_dir = (data / "valannot").string();
  options.max_images = 6;
  options.segmenter.model_path = model.string();
  options.segmenter.intra_op_threads = 1;
  std::ostringstream out;
  auto result = EvalRoadSegmentation(options, out);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result.value().frames, 6);
  // Floor: see models/README.md (road IoU of these 6 frames with the shipped weights, less a
  // margin for libtorch/oneDNN rounding on other CPUs). Predicting all road scores ~0.3 here.
  EXPECT_GT(result.value().score.Iou(), kShippedIouFloor) << out.str();
}

// The unusable-frame flag on a drive the thresholds were not chosen on (CamVid 0006R0; they
// were set between the clean and degraded frames of 0001TP, 0016E5 and rendered campus frames,
// models/README.md): at most 5 % of its clean frames flagged, at least 95 % of each degraded way.
TEST(ShippedModelTest, FlagsUnreadableFramesOfAnotherDrive) {
  const fs::path data = fs::path(AUTOPILOT_SOURCE_DIR) / ".." / "shared" / "data" / "camvid";
  const fs::path model = fs::path(AUTOPILOT_SOURCE_DIR) / "models" / "enet_road.pt";
  if (!fs::is_directory(data / "train") || !fs::is_directory(data / "trainannot")) {
    GTEST_SKIP() << "CamVid not found under " << data << " (../shared/data is optional)";
  }
  EvalSegmentationOptions options;
  options.images_dir = (data / "train").string();
  options.labels_dir = (data / "trainannot").string();
  options.drives = {"0006R0"};
  options.max_images = 20;
  options.degradations = true;
  options.segmenter.model_path = model.string();
  options.segmenter.intra_op_threads = 1;
  std::ostringstream out;
  auto result = EvalRoadSegmentation(options, out);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  ASSERT_EQ(result.value().frames, 20);
  EXPECT_LE(result.value().clean.flagged, 1) << out.str();
  ASSERT_EQ(result.value().degraded.size(), 5U);
  for (const auto& [way, stats] : result.value().degraded) {
    EXPECT_GE(stats.flagged, 19) << way << "\n" << out.str();
  }
}

}  // namespace
}  // namespace autopilot::perception
