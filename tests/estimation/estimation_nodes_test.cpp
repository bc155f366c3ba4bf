// The estimation tasks (ekf, lidar_odometry, map_matching) driven through their channels on a
// virtual clock: IMU, MEGA_STATE and GNSS_FIX in -> POSE_ESTIMATE out; SCAN in -> LIDAR_ODOMETRY
// and MAP_MATCH out; with a camera, DEPTH_IMAGE (frames the simulator renders of the campus) in
// -> VISUAL_ODOMETRY, ROAD_BOUNDARY and ROAD_MATCH out. The site is the bundled campus
// (config/sim.toml).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "../perception/rendered_camera.hpp"
#include "../support/sim_config.hpp"
#include "autopilot/config/app_config.hpp"
#include "autopilot/config/channels.hpp"
#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/estimation/estimation_graph.hpp"
#include "autopilot/gnss_fix_t.hpp"
#include "autopilot/imu_t.hpp"
#include "autopilot/initial_pose_t.hpp"
#include "autopilot/lidar_odometry_t.hpp"
#include "autopilot/map_match_t.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/perception/camera_frames.hpp"
#include "autopilot/pose_estimate_t.hpp"
#include "autopilot/road_segmentation_t.hpp"
#include "autopilot/scan_t.hpp"
#include "autopilot/sim/depth_render.hpp"
#include "autopilot/sim/site.hpp"
#include "autopilot/sim/world.hpp"
#include "autopilot/telemetry/lcm_encoder.hpp"

namespace autopilot::estimation {

using namespace autopilot::config;

namespace {

template <class T>
core::LatestChannel<T>* Add(core::ChannelRegistry* reg, const char* name) {
  return &reg->AddLatest<T>(ChannelSpecOf(name), telemetry::LcmEncoder<T>());
}

class EstimationNodesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto config = testing::LoadSimConfig();
    ASSERT_TRUE(config.ok()) << config.status().ToString();
    config_ = std::move(config).value();
    auto site = sim::LoadSite(config_.site_path);
    ASSERT_TRUE(site.ok()) << site.status().ToString();
    origin_lat_ = site->origin.lat_deg;
    origin_lon_ = site->origin.lon_deg;
    registry_ = std::make_unique<core::ChannelRegistry>(clock_);
    scan_ = Add<autopilot::scan_t>(registry_.get(), kScan);
    imu_ = Add<autopilot::imu_t>(registry_.get(), kImu);
    gnss_ = Add<autopilot::gnss_fix_t>(registry_.get(), kGnssFix);
    mega_ = Add<autopilot::mega_state_t>(registry_.get(), kMegaState);
    auto graph = EstimationGraph::Create(config_, 0, registry_.get());
    ASSERT_TRUE(graph.ok()) << graph.status().ToString();
    graph_ = std::move(graph).value();
    ekf_ = graph_->StepFor(kEkfTask);
    lidar_ = graph_->StepFor(kLidarOdometryTask);
    matching_ = graph_->StepFor(kMapMatchingTask);
    ASSERT_TRUE(ekf_ && lidar_ && matching_);
    EXPECT_TRUE(graph_->has_task(kMapMatchingTask));  // sim.toml matches the walls
    pose_ = graph_->pose();
    odometry_ = registry_->FindLatest<autopilot::lidar_odometry_t>(kLidarOdometry);
    match_ = registry_->FindLatest<autopilot::map_match_t>(kMapMatch);
    ASSERT_TRUE(pose_ && odometry_ && match_);
  }

  void Run(const core::TaskStep& step) {
    core::TaskContext ctx;
    ctx.now_us = clock_.NowUs();
    ctx.release_us = ctx.now_us;
    step(ctx);
  }

  // The robot at rest for `seconds`: IMU and MEGA_STATE at 100 Hz, a GNSS fix at the site's
  // origin at 5 Hz (a good one: 9 satellites, HDOP 0.9); the EKF steps on each IMU sample.
  // `facing_east`: the magnetometer reads the site's field (sim.toml's hard iron included) with
  // the robot facing east, so the calibrated magnetometer gives the EKF its heading at rest.
  // `hdop`: the fixes' HDOP (above estimation.gnss_max_hdop they fail the EKF's quality gate).
  void StandStill(double seconds, bool facing_east = false, float hdop = 0.9f) {
    const int steps = static_cast<int>(seconds * 100.0);
    for (int i = 0; i < steps; ++i) {
      clock_.AdvanceTo(clock_.NowUs() + 10'000);
      const core::TimeUs t = clock_.NowUs();
      autopilot::mega_state_t m{};
      m.motor_duty = 0.0f;
      for (float& r : m.ir_range_m) r = -1.0f;
      mega_->Publish(t, m);
      if (i % 20 == 0) {
        autopilot::gnss_fix_t g{};
        g.has_fix = true;
        g.lat_deg = origin_lat_;
        g.lon_deg = origin_lon_;
        g.quality = 1;
        g.sats_used = 9;
        g.hdop = hdop;
        g.rmc_status = "A";
        g.rmc_mode = "A";
        g.has_velocity = true;
        g.speed_mps = 0.0f;
        g.course_deg = -1.0f;
        gnss_->Publish(t, g);
      }
      autopilot::imu_t s{};
      s.accel_mps2[2] = 9.81f;
      if (facing_east) {
        // Field east 0.8, north 21.0, up -43.0 uT in the body frame at yaw 0 (x east), plus
        // the hard iron (12, -7, 30).
        s.mag_ut[0] = 0.8f + 12.0f;
        s.mag_ut[1] = 21.0f - 7.0f;
        s.mag_ut[2] = -43.0f + 30.0f;
      }
      imu_->Publish(t, s);
      Run(ekf_);
    }
  }

  // A revolution inside an 8 m x 6 m room with a 1 m pillar, the lidar at (x_m, 0).
  void PublishRoomScan(double x_m, bool complete = true) {
    autopilot::scan_t s{};
    s.complete = complete;
    s.scan_frequency_hz = 7.0f;
    for (int i = 0; i < 720; ++i) {
      const double a = -M_PI + i * M_PI / 360.0;
      const double c = std::cos(a), sn = std::sin(a);
      double r = 1e9;
      if (c > 1e-9) r = std::min(r, (4.0 - x_m) / c);
      if (c < -1e-9) r = std::min(r, (-4.0 - x_m) / c);
      if (sn > 1e-9) r = std::min(r, 3.0 / sn);
      if (sn < -1e-9) r = std::min(r, -3.0 / sn);
      // The pillar's face x = 2 - x_m for y in [1, 2].
      if (c > 1e-9) {
        const double t = (2.0 - x_m) / c;
        const double y = t * sn;
        if (y >= 1.0 && y <= 2.0) r = std::min(r, t);
      }
      s.angle_rad.push_back(static_cast<float>(a));
      s.range_m.push_back(static_cast<float>(r));
      s.time_offset_us.push_back(i * 200);
    }
    s.num_samples = static_cast<std::int32_t>(s.angle_rad.size());
    // Published as the driver does, once the revolution (144 ms) has ended.
    scan_->Publish(clock_.NowUs() - 144'000, s);
  }

  core::VirtualClock clock_{1'000'000};
  AppConfig config_;
  double origin_lat_ = 0.0, origin_lon_ = 0.0;
  std::unique_ptr<core::ChannelRegistry> registry_;
  core::LatestChannel<autopilot::scan_t>* scan_ = nullptr;
  core::LatestChannel<autopilot::imu_t>* imu_ = nullptr;
  core::LatestChannel<autopilot::gnss_fix_t>* gnss_ = nullptr;
  core::LatestChannel<autopilot::mega_state_t>* mega_ = nullptr;
  std::unique_ptr<EstimationGraph> graph_;
  core::TaskStep ekf_, lidar_, matching_;
  const core::LatestChannel<autopilot::pose_estimate_t>* pose_ = nullptr;
  const core::LatestChannel<autopilot::lidar_odometry_t>* odometry_ = nullptr;
  const core::LatestChannel<autopilot::map_match_t>* match_ = nullptr;
};

TEST_F(EstimationNodesTest, EkfNodeTakesItsPositionFromGnssAndPublishesEachStep) {
  StandStill(3.0);
  const auto e = pose_->Latest();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->header.seq, 299);  // one POSE_ESTIMATE per IMU sample
  EXPECT_TRUE(e->payload.position_initialised) << e->payload.status;
  EXPECT_LT(std::hypot(e->payload.x_m, e->payload.y_m), 1.0);  // the fixes are at the origin
  EXPECT_LT(std::abs(e->payload.speed_mps), 0.05f);            // at rest: zero-velocity updates
  // The heading needs motion (or a calibrated magnetometer): not converged, and it says why.
  EXPECT_FALSE(e->payload.converged);
  EXPECT_FALSE(e->payload.heading_initialised);
  EXPECT_NE(e->payload.status.find("no heading"), std::string::npos) << e->payload.status;
}

// Beside a building every fix fails the quality gate: no position, until INITIAL_POSE says
// where the robot stands. The EKF then holds that position with the told uncertainty (not yet
// converged: map matching has to pin it down) and its heading from the magnetometer.
TEST_F(EstimationNodesTest, EkfNodeTakesTheToldPoseWhereNoFixPassesTheGate) {
  StandStill(2.0, true, 8.0f);
  auto e = pose_->Latest();
  ASSERT_TRUE(e);
  EXPECT_FALSE(e->payload.position_initialised);
  EXPECT_NE(e->payload.status.find("no GNSS fix passed"), std::string::npos) << e->payload.status;

  auto* told = registry_->FindLatest<autopilot::initial_pose_t>(kInitialPose);
  ASSERT_TRUE(told);  // the EKF node's input, logged
  autopilot::initial_pose_t p{};
  p.header.sample_time_us = clock_.NowUs();
  p.x_m = 5.0;
  p.y_m = -3.0;
  p.position_stddev_m = 4.0f;
  p.source = "start place: Main Building";
  told->Publish(clock_.NowUs(), p);
  StandStill(0.5, true, 8.0f);
  e = pose_->Latest();
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->payload.position_initialised);
  EXPECT_TRUE(e->payload.heading_initialised);
  EXPECT_NEAR(e->payload.x_m, 5.0, 0.05);
  EXPECT_NEAR(e->payload.y_m, -3.0, 0.05);
  EXPECT_FALSE(e->payload.converged);
  EXPECT_NE(e->payload.status.find("position stddev 4.0"), std::string::npos) << e->payload.status;
}

TEST_F(EstimationNodesTest, LidarOdometryNodeMeasuresTheMotionBetweenScans) {
  StandStill(0.5);
  PublishRoomScan(0.0);
  Run(lidar_);
  // The first revolution is the keyscan: an invalid result that says so.
  ASSERT_TRUE(odometry_->Latest());
  EXPECT_FALSE(odometry_->Latest()->header.valid);
  EXPECT_NE(odometry_->Latest()->payload.quality.find("keyscan"), std::string::npos);
  core::TimeUs previous_end_us = -1;
  for (int k = 1; k <= 3; ++k) {
    StandStill(0.15);
    PublishRoomScan(0.08 * k);  // 8 cm forward a revolution
    Run(lidar_);
    const auto o = odometry_->Latest();
    ASSERT_TRUE(o) << k;
    ASSERT_TRUE(o->header.valid) << k << ": " << o->payload.quality;
    // Each increment spans the revolution before it: 8 cm straight ahead.
    EXPECT_NEAR(o->payload.dx_m, 0.08, 0.01) << k;
    EXPECT_NEAR(o->payload.dy_m, 0.0, 0.01) << k;
    EXPECT_NEAR(o->payload.dyaw_rad, 0.0, 0.005) << k;
    EXPECT_GT(o->payload.num_points, 600) << k;
    if (previous_end_us >= 0) {
      EXPECT_EQ(o->payload.from_time_us, previous_end_us) << k;
    }
    previous_end_us = o->header.sample_time_us;
  }
  EXPECT_EQ(odometry_->Latest()->header.seq, 3);  // one result per revolution
}

// The map_matching node: each whole scan, at most every estimation.map_match_interval_s (0.5 s
// in sim.toml), against the site's walls around the estimate at the scan's time -> MAP_MATCH.
// Without a heading there is no prior to search around, and nothing is published.
TEST_F(EstimationNodesTest, MapMatchingNodeMatchesWholeScansAtItsInterval) {
  StandStill(1.0);  // a position from GNSS, no heading yet
  ASSERT_FALSE(pose_->Latest()->payload.heading_initialised);
  PublishRoomScan(0.0);
  Run(matching_);
  EXPECT_FALSE(match_->Latest());

  StandStill(1.0, /*facing_east=*/true);  // the calibrated magnetometer gives the heading
  ASSERT_TRUE(pose_->Latest()->payload.heading_initialised) << pose_->Latest()->payload.status;
  PublishRoomScan(0.0);
  Run(matching_);
  ASSERT_TRUE(match_->Latest());
  const std::int64_t first = match_->Latest()->header.seq;
  // At the time of the revolution's last point (the scan is deskewed to it).
  EXPECT_EQ(match_->Latest()->header.sample_time_us,
            scan_->Latest()->header.sample_time_us + 719 * 200);
  Run(matching_);  // the same scan again: nothing new
  EXPECT_EQ(match_->Latest()->header.seq, first);
  StandStill(0.15, true);
  PublishRoomScan(0.0);  // the next revolution, 0.15 s later: within the interval
  Run(matching_);
  EXPECT_EQ(match_->Latest()->header.seq, first);
  StandStill(0.5, true);
  PublishRoomScan(0.0, /*complete=*/false);  // a partial revolution is never matched
  Run(matching_);
  EXPECT_EQ(match_->Latest()->header.seq, first);
  StandStill(0.15, true);
  PublishRoomScan(0.0);  // whole, and past the interval
  Run(matching_);
  EXPECT_EQ(match_->Latest()->header.seq, first + 1);
}

// The camera rows: the colour and depth frames of the Astra the simulator renders, standing on
// the campus's road south of the default start and driving east at 0.8 m/s (10 Hz frames).
class CameraNodesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto config = testing::LoadSimConfig();
    ASSERT_TRUE(config.ok()) << config.status().ToString();
    config_ = std::move(config).value();
    config_.camera.visual_odometry = true;
    config_.camera.road_obstacles = true;  // ROAD_BOUNDARY too
    config_.estimation.map_match_interval_s = 0.0;
    auto site = sim::LoadSite(config_.site_path);
    ASSERT_TRUE(site.ok()) << site.status().ToString();
    sim::World::Options wo = sim::WorldOptionsFromSite(*site, 1);
    wo.pedestrians = 0;
    auto world = sim::World::FromOsmFile(site->map_path, wo);
    ASSERT_TRUE(world.ok()) << world.status().ToString();
    world_.emplace(std::move(world).value());
    registry_ = std::make_unique<core::ChannelRegistry>(clock_);
    Add<autopilot::scan_t>(registry_.get(), kScan);
    Add<autopilot::imu_t>(registry_.get(), kImu);
    Add<autopilot::gnss_fix_t>(registry_.get(), kGnssFix);
    Add<autopilot::mega_state_t>(registry_.get(), kMegaState);
    frames_ = &registry_->AddLatest<perception::DepthFrame>(ChannelSpecOf(kDepthImage));
    auto graph = EstimationGraph::Create(config_, 0, registry_.get());
    ASSERT_TRUE(graph.ok()) << graph.status().ToString();
    graph_ = std::move(graph).value();
    EXPECT_TRUE(graph_->has_task(kVisualOdometryTask));
    EXPECT_TRUE(graph_->has_task(kSegmentationTask));
    vo_ = graph_->StepFor(kVisualOdometryTask);
    segmentation_ = graph_->StepFor(kSegmentationTask);
    ASSERT_TRUE(vo_ && segmentation_);
    odometry_ = registry_->FindLatest<autopilot::lidar_odometry_t>(kVisualOdometry);
    boundary_ = registry_->FindLatest<perception::RoadBoundary>(kRoadBoundary);
    ASSERT_TRUE(odometry_ && boundary_);
  }

  // The frame seen from base_link at (x, y, yaw), published as the camera row does.
  void PublishFrame(double x, double y, double yaw) {
    const perception::PinholeCamera c = DepthCameraOf(config_.camera, config_.vehicle);
    const sim::DepthCameraModel m = testing::SimModelOf(c);
    const sim::RgbdImage img = sim::RenderRgbd(
        *world_, {x + std::cos(yaw) * c.x_m, y + std::sin(yaw) * c.x_m, c.z_m, yaw, c.pitch_rad}, m,
        1.0, nullptr, 0.0);
    perception::DepthFrame f;
    f.time_us = clock_.NowUs();
    f.width = img.width;
    f.height = img.height;
    f.depth_m = img.depth_m;
    f.rgb = img.rgb;
    frames_->Publish(f.time_us, std::move(f));
  }

  void Run(const core::TaskStep& step) {
    core::TaskContext ctx;
    ctx.now_us = clock_.NowUs();
    ctx.release_us = ctx.now_us;
    step(ctx);
  }

  core::VirtualClock clock_{1'000'000};
  AppConfig config_;
  std::optional<sim::World> world_;
  std::unique_ptr<core::ChannelRegistry> registry_;
  core::LatestChannel<perception::DepthFrame>* frames_ = nullptr;
  std::unique_ptr<EstimationGraph> graph_;
  core::TaskStep vo_, segmentation_;
  const core::LatestChannel<autopilot::lidar_odometry_t>* odometry_ = nullptr;
  const core::LatestChannel<perception::RoadBoundary>* boundary_ = nullptr;
};

// Each frame's motion since the one before: 8 cm ahead a frame, in base_link, valid from the
// second frame on (the first has nothing to compare with).
TEST_F(CameraNodesTest, VisualOdometryNodeMeasuresEachFramesMotion) {
  double x = -19.5;
  for (int k = 0; k < 6; ++k) {
    clock_.AdvanceTo(clock_.NowUs() + 100'000);
    PublishFrame(x, -35.0, 0.0);
    Run(vo_);
    const auto o = odometry_->Latest();
    ASSERT_TRUE(o);
    EXPECT_EQ(o->header.seq, k);
    if (k == 0) {
      EXPECT_FALSE(o->header.valid);
    } else {
      ASSERT_TRUE(o->header.valid) << o->payload.quality;
      EXPECT_NEAR(o->payload.dx_m, 0.08, 0.02);
      EXPECT_NEAR(o->payload.dy_m, 0.0, 0.02);
      EXPECT_NEAR(o->payload.dyaw_rad, 0.0, 0.01);
      EXPECT_EQ(o->payload.from_time_us, clock_.NowUs() - 100'000);
    }
    x += 0.08;
  }
}

// ENet on the frames at most every camera.segmentation_interval_s (1 s in sim.toml): of 10 Hz
// frames over 2 s, two segmentations; each gives the not-road boundary ahead on the ground.
TEST_F(CameraNodesTest, SegmentationNodeSegmentsAtItsIntervalAndFindsTheRoadsBoundary) {
  std::int64_t last = -1;
  int segmented = 0;
  for (int k = 0; k < 20; ++k) {
    clock_.AdvanceTo(clock_.NowUs() + 100'000);
    PublishFrame(-19.5 + 0.08 * k, -35.0, 0.0);
    Run(segmentation_);
    const auto b = boundary_->Latest();
    if (!b || b->header.seq == last) continue;
    last = b->header.seq;
    ++segmented;
    EXPECT_EQ(b->payload.time_us, clock_.NowUs());
    ASSERT_FALSE(b->payload.x_m.empty());
    for (std::size_t i = 0; i < b->payload.x_m.size(); ++i) {
      EXPECT_GT(b->payload.x_m[i], 0.0f);  // ahead, on the ground, within reach
      EXPECT_LE(std::hypot(b->payload.x_m[i], b->payload.y_m[i]),
                config_.camera.road_obstacle_max_range_m + 0.5);
      EXPECT_GE(b->payload.confidence[i], config_.camera.road_obstacle_min_confidence);
    }
  }
  EXPECT_EQ(segmented, 2);
}

// Every segmented frame is published on ROAD_SEGMENTATION: a street frame as usable, with its
// road share; a frame the lens cap covers (one flat grey) as unusable, with the reason, and
// then no not-road boundary comes from it.
TEST_F(CameraNodesTest, SegmentationNodePublishesWhetherEachFrameIsReadable) {
  const auto* seg = registry_->FindLatest<autopilot::road_segmentation_t>(kRoadSegmentation);
  ASSERT_NE(seg, nullptr);
  clock_.AdvanceTo(clock_.NowUs() + 100'000);
  PublishFrame(-19.5, -35.0, 0.0);
  Run(segmentation_);
  auto street = seg->Latest();
  ASSERT_TRUE(street);
  EXPECT_TRUE(street->header.valid) << street->payload.quality;
  EXPECT_EQ(street->payload.quality, "ok");
  EXPECT_EQ(street->header.sample_time_us, clock_.NowUs());
  EXPECT_EQ(street->payload.width, config_.camera.depth_width);
  EXPECT_GT(street->payload.road_fraction, 0.1F);
  EXPECT_GT(street->payload.texture, config_.camera.segmentation_min_texture);
  const auto boundary_seq = boundary_->Latest()->header.seq;

  clock_.AdvanceTo(clock_.NowUs() + 1'100'000);  // past segmentation_interval_s
  PublishFrame(-19.4, -35.0, 0.0);
  perception::DepthFrame covered = frames_->Latest()->payload;
  std::fill(covered.rgb.begin(), covered.rgb.end(), std::uint8_t{90});
  frames_->Publish(covered.time_us, std::move(covered));
  Run(segmentation_);
  auto flat = seg->Latest();
  ASSERT_TRUE(flat);
  EXPECT_EQ(flat->header.seq, street->header.seq + 1);
  EXPECT_FALSE(flat->header.valid);
  EXPECT_LT(flat->payload.texture, 0.01F);
  EXPECT_EQ(flat->payload.quality.rfind("frame not readable", 0), 0U) << flat->payload.quality;
  EXPECT_EQ(boundary_->Latest()->header.seq, boundary_seq);
}

}  // namespace
}  // namespace autopilot::estimation
