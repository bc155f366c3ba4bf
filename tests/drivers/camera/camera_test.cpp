// The camera's frame sources: a folder recorded as the Astra gives its frames (640x480 colour,
// 16-bit millimetre depth PNGs, a time index), rendered by the simulator with a kerb and a box
// in view, replays at its recorded times on a virtual clock, pairs and scales into the frames the
// depth pipeline takes, and the pipeline finds the obstacles where they are. Bad recordings and
// missing devices (the real V4L2 and OpenNI2 libraries, no camera here) give their reasons.

#include "autopilot/drivers/camera.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "../../perception/rendered_camera.hpp"
#include "autopilot/perception/depth_obstacles.hpp"
#include "autopilot/sim/depth_render.hpp"
#include "autopilot/sim/world.hpp"

namespace autopilot::drivers {
namespace {

namespace fs = std::filesystem;

using testing::Box;

// A 12 cm kerb across the road and a box beside it.
constexpr Box kKerb{2.4, -1.5, 2.55, 1.5, 0.12};
constexpr Box kBox{3.8, 0.8, 4.3, 1.3, 1.0};

sim::World World() { return testing::RoadWorldWith({kKerb, kBox}); }

// The robot at the origin facing east (base_link = map), the Astra at 640x480 or binned.
perception::PinholeCamera Astra(int width, int height) {
  perception::PinholeCamera c;
  c.x_m = 0.2;
  c.z_m = 0.3;
  c.pitch_rad = 0.25;
  const double s = width / 640.0;
  c.width = width;
  c.height = height;
  c.fx_px = c.fy_px = 570.0 * s;
  c.cx_px = 0.5 * (width - 1);
  c.cy_px = 0.5 * (height - 1);
  return c;
}

class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(fs::temp_directory_path() /
              (name + "_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
               "_" + std::to_string(reinterpret_cast<std::uintptr_t>(this)))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// Records `n` frames at 30 Hz as the Astra would give them: the rendered colour, and the depth
// (0.6-8 m, with its range noise) in millimetres. Returns the depth of frame 0 in metres.
std::vector<float> Record(const fs::path& dir, int n) {
  const sim::World world = World();
  const auto c = Astra(640, 480);
  const sim::DepthCameraPose pose{c.x_m, c.y_m, c.z_m, c.yaw_rad, c.pitch_rad};
  std::mt19937_64 rng(3);
  std::ofstream index(dir / "frames.csv");
  index << std::fixed << std::setprecision(6);
  index << "# time_s,colour,depth (as recorded from the Astra)\n";
  std::vector<float> first;
  for (int k = 0; k < n; ++k) {
    const sim::DepthImage d = sim::RenderDepth(world, pose, testing::SimModelOf(c), &rng);
    const sim::RgbdImage rgb = sim::RenderRgbd(world, pose, testing::SimModelOf(c), 1.0, &rng, 2.0);
    cv::Mat mm(d.height, d.width, CV_16UC1);
    for (int i = 0; i < d.width * d.height; ++i)
      mm.at<std::uint16_t>(i) =
          static_cast<std::uint16_t>(std::lround(d.depth_m[static_cast<std::size_t>(i)] * 1000.0f));
    if (k == 0) {
      first.resize(d.depth_m.size());
      for (int i = 0; i < d.width * d.height; ++i)
        first[static_cast<std::size_t>(i)] = mm.at<std::uint16_t>(i) * 1e-3f;
    }
    const cv::Mat in(rgb.height, rgb.width, CV_8UC3, const_cast<std::uint8_t*>(rgb.rgb.data()));
    cv::Mat bgr;
    cv::cvtColor(in, bgr, cv::COLOR_RGB2BGR);
    const std::string cn = "colour_" + std::to_string(k) + ".png";
    const std::string dn = "depth_" + std::to_string(k) + ".png";
    EXPECT_TRUE(cv::imwrite((dir / cn).string(), bgr));
    EXPECT_TRUE(cv::imwrite((dir / dn).string(), mm));
    index << 100.0 + k / 30.0 << "," << cn << "," << dn << "\n";
  }
  return first;
}

TEST(FolderSourceTest, ARecordingReplaysAtItsTimesIntoTheDepthPipeline) {
  TempDir dir("rgbd_recording");
  const std::vector<float> depth0 = Record(dir.path(), 6);
  RgbdCamera camera(nullptr, MakeFolderSource({dir.path().string(), false}), {160, 120});
  ASSERT_TRUE(camera.Open(5'000'000).ok());
  EXPECT_EQ(camera.State(), "open");
  auto made = perception::DepthObstacles::Create(Astra(160, 120), {});
  ASSERT_TRUE(made.ok()) << made.status().ToString();
  // The camera task at 100 Hz on a virtual clock from t = 5 s.
  std::vector<core::TimeUs> times;
  for (core::TimeUs t = 5'000'000; t < 5'400'000; t += 10'000) {
    RgbdFrame f;
    if (!camera.Step(t, &f)) continue;
    times.push_back(f.time_us);
    ASSERT_EQ(f.width, 160);
    ASSERT_EQ(f.height, 120);
    ASSERT_EQ(f.depth_m.size(), 160u * 120u);
    ASSERT_EQ(f.rgb.size(), 160u * 120u * 3u);
    const perception::DepthObstacleResult r = made->Detect(f.depth_m);
    int kerb = 0, box = 0, elsewhere = 0;
    for (const auto& p : r.obstacle_points_base) {
      if (testing::NearBox(p, kKerb, 0.1)) {
        ++kerb;
      } else if (testing::NearBox(p, kBox, 0.1)) {
        ++box;
      } else {
        ++elsewhere;
      }
    }
    EXPECT_TRUE(r.ground_found) << r.note;
    EXPECT_GE(kerb, 10) << "frame " << times.size();
    EXPECT_GE(box, 10);
    EXPECT_EQ(elsewhere, 0);
  }
  // Six frames, 1/30 s apart from the first poll (each at the first 10 ms step after it is due).
  ASSERT_EQ(times.size(), 6u);
  for (std::size_t k = 0; k < times.size(); ++k)
    EXPECT_NEAR(static_cast<double>(times[k] - 5'000'000), static_cast<double>(k) * 1e6 / 30.0, 1.0)
        << k;
  EXPECT_EQ(camera.State(), "finished");
  const RgbdCameraCounters n = camera.counters();
  EXPECT_EQ(n.frames, 6u);
  EXPECT_EQ(n.unpaired, 0u);
  EXPECT_EQ(n.bad_frames, 0u);

  // At the recorded size the depth comes back to the millimetre, pixel for pixel.
  RgbdCamera full(nullptr, MakeFolderSource({dir.path().string(), false}), {640, 480});
  ASSERT_TRUE(full.Open(0).ok());
  RgbdFrame f;
  ASSERT_TRUE(full.Step(0, &f));
  ASSERT_EQ(f.depth_m.size(), depth0.size());
  for (std::size_t i = 0; i < depth0.size(); ++i) ASSERT_FLOAT_EQ(f.depth_m[i], depth0[i]) << i;
}

TEST(FolderSourceTest, ASlowReaderGetsTheNewestFrameAndALoopStartsAgain) {
  TempDir dir("rgbd_loop");
  Record(dir.path(), 4);
  RgbdCamera camera(nullptr, MakeFolderSource({dir.path().string(), true}), {160, 120});
  ASSERT_TRUE(camera.Open(0).ok());
  RgbdFrame f;
  ASSERT_TRUE(camera.Step(0, &f));
  EXPECT_EQ(f.time_us, 0);
  // 0.07 s later frames 1 and 2 are due: the newest only.
  ASSERT_TRUE(camera.Step(70'000, &f));
  EXPECT_NEAR(static_cast<double>(f.time_us), 2e6 / 30.0, 1.0);
  // Frame 3, the last, is due at 0.1 s; the loop starts again at once, and its frame 0 is the
  // newest.
  ASSERT_TRUE(camera.Step(100'000, &f));
  EXPECT_EQ(f.time_us, 100'000);
  EXPECT_FALSE(camera.Step(110'000, &f));
  ASSERT_TRUE(camera.Step(140'000, &f));
  EXPECT_NEAR(static_cast<double>(f.time_us), 100'000 + 1e6 / 30.0, 1.0);
  EXPECT_EQ(camera.State(), "open");
}

TEST(FolderSourceTest, BadRecordingsSayWhatIsWrong) {
  TempDir dir("rgbd_bad");
  const auto open = [&](const std::string& index) {
    std::ofstream(dir.path() / "frames.csv") << index;
    return MakeFolderSource({dir.path().string(), false})->Open();
  };
  const auto missing = MakeFolderSource({(dir.path() / "nowhere").string(), false})->Open();
  EXPECT_EQ(missing.code(), core::StatusCode::kNotFound);
  EXPECT_NE(missing.message().find("frames.csv"), std::string::npos) << missing.message();
  const core::Status three = open("0.0,a.png,b.png\n0.1,a.png\n");
  EXPECT_NE(three.message().find("frames.csv:2: expected time_s,colour,depth"), std::string::npos)
      << three.message();
  const core::Status time = open("# a comment\nsoon,a.png,b.png\n");
  EXPECT_NE(time.message().find("frames.csv:2: time_s 'soon' is not a number"), std::string::npos)
      << time.message();
  const core::Status order = open("0.2,a.png,b.png\n0.1,a.png,b.png\n");
  EXPECT_NE(order.message().find("frames.csv:2: times must increase"), std::string::npos);
  const core::Status none = open("0.2,,\n");
  EXPECT_NE(none.message().find("neither a colour nor a depth file"), std::string::npos);
  EXPECT_NE(open("# empty\n").message().find("no frames"), std::string::npos);

  // A corrupt depth PNG and an 8-bit one are counted and skipped; the good frame after them
  // comes.
  Record(dir.path(), 3);
  std::ofstream(dir.path() / "depth_0.png") << "\x89PNG\r\n\x1a\n truncated";
  cv::imwrite((dir.path() / "depth_1.png").string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(9)));
  RgbdCamera camera(nullptr, MakeFolderSource({dir.path().string(), false}), {160, 120});
  ASSERT_TRUE(camera.Open(0).ok());
  int frames = 0;
  for (core::TimeUs t = 0; t < 200'000; t += 10'000) {
    RgbdFrame f;
    frames += camera.Step(t, &f) ? 1 : 0;
  }
  EXPECT_EQ(frames, 1);
  EXPECT_EQ(camera.counters().bad_frames, 2u);
}

TEST(ScaleFrameTest, DepthByNearestNeighbourColourByArea) {
  RgbdFrame f;
  f.width = 4;
  f.height = 2;
  f.depth_m = {1, 1, 5, 5, 1, 1, 5, 5};
  f.rgb.assign(4 * 2 * 3, 0);
  for (int i = 0; i < 4; ++i) f.rgb[static_cast<std::size_t>(i) * 3] = i < 2 ? 0 : 200;
  const RgbdFrame s = ScaleFrame(f, 2, 1);
  ASSERT_EQ(s.depth_m.size(), 2u);
  EXPECT_FLOAT_EQ(s.depth_m[0], 1.0f);  // never a mixed 3 m at a depth edge
  EXPECT_FLOAT_EQ(s.depth_m[1], 5.0f);
  ASSERT_EQ(s.rgb.size(), 6u);
  EXPECT_EQ(s.rgb[3], 100);  // the area of the right half: 200 in row 0, 0 in row 1
  RgbdFrame depth_only = f;
  depth_only.rgb.clear();
  EXPECT_TRUE(ScaleFrame(depth_only, 2, 1).rgb.empty());
}

TEST(CameraDevicesTest, AMissingColourCameraSaysSoAndIsRetriedOnSchedule) {
  auto v4l2 = MakeV4l2ColourSource({"/dev/video_autopilot_missing", 640, 480, 30.0});
  const core::Status s = v4l2->Open();
  EXPECT_EQ(s.code(), core::StatusCode::kUnavailable);
  EXPECT_EQ(s.message(), "v4l2 /dev/video_autopilot_missing 640x480: no such device");
  // A file that is not a capture device is refused by the V4L2 backend.
  const core::Status not_camera = MakeV4l2ColourSource({"/dev/null", 640, 480, 30.0})->Open();
  EXPECT_EQ(not_camera.code(), core::StatusCode::kUnavailable);
  EXPECT_NE(not_camera.message().find("cannot be opened as a capture device"), std::string::npos)
      << not_camera.message();
  EXPECT_FALSE(MakeV4l2ColourSource({"/dev/video0", 640, 480, 0.0})->Open().ok());
}

TEST(CameraDevicesTest, NoDepthCameraGivesOpenNi2sReasonAndTheCameraKeepsTrying) {
  TempDir dir("rgbd_devices");
  OpenNi2DepthOptions o;
  o.uri = (dir.path() / "missing.oni").string();
  const core::Status s = MakeOpenNi2DepthSource(o)->Open();
  EXPECT_EQ(s.code(), core::StatusCode::kUnavailable);
  EXPECT_NE(s.message().find("openni2 " + o.uri + ": "), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("missing.oni"), std::string::npos) << s.message();

  // The Astra with no device plugged in: the camera reports it, stays "reopening", and tries
  // again once a retry_s has passed (a frame folder appearing later is not its business).
  RgbdCameraOptions co;
  co.retry_s = 1.0;
  RgbdCamera camera(MakeV4l2ColourSource({"/dev/video_autopilot_missing", 640, 480, 30.0}),
                    MakeOpenNi2DepthSource({}), co);
  const core::Status open = camera.Open(0);
  EXPECT_FALSE(open.ok());
  EXPECT_NE(open.message().find("openni2 any device: "), std::string::npos) << open.message();
  EXPECT_EQ(camera.State(), "reopening");
  RgbdFrame f;
  for (core::TimeUs t = 0; t < 3'000'000; t += 100'000) EXPECT_FALSE(camera.Step(t, &f));
  EXPECT_EQ(camera.State(), "reopening");
  EXPECT_EQ(camera.counters().frames, 0u);
  EXPECT_EQ(camera.Describe(), "openni2 any device + v4l2 /dev/video_autopilot_missing 640x480");
}

}  // namespace
}  // namespace autopilot::drivers
