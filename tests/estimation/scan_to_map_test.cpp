#include "autopilot/estimation/scan_to_map.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "autopilot/estimation/icp_matcher.hpp"
#include "autopilot/estimation/lidar_slam.hpp"

#include "synthetic_world.hpp"

namespace autopilot::estimation {
namespace {

constexpr double kPi = 3.14159265358979323846;

using testing::AddBox;
using testing::RayCast;
using testing::Room;
using testing::Segment;



// A 361-beam, 180 deg scan from `pose` with 1 cm range noise, returns beyond `max_range_m` lost.
std::vector<Eigen::Vector2d> Scan(const std::vector<Segment>& world, const Pose2d& pose,
                                  double max_range_m, std::mt19937& rng, int beams = 361,
                                  double fov_rad = kPi) {
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Eigen::Vector2d> points;
  for (int i = 0; i < beams; ++i) {
    const double a = -0.5 * fov_rad + fov_rad * i / (beams - 1);
    const double r = RayCast(world, {pose.x_m, pose.y_m}, pose.yaw_rad + a);
    if (!(r < max_range_m)) continue;
    const double rn = r + noise(rng);
    points.emplace_back(rn * std::cos(a), rn * std::sin(a));
  }
  return points;
}


std::unique_ptr<ScanToMapOdometry> Make(const ScanToMapOdometry::Options& o = {}) {
  auto made = ScanToMapOdometry::Create(o);
  EXPECT_TRUE(made.ok()) << made.status().ToString();
  return std::move(made).value();
}

// A drive around the room's centre box with odometry 10 % long, drifting 0.4 deg a scan.
TEST(ScanToMapOdometry, FollowsARoomDriveFarBetterThanItsBiasedPrior) {
  const std::vector<Segment> world = Room();
  std::mt19937 rng(3);
  auto odo = Make();
  Pose2d truth{-4.0, -1.36, 0.0};
  Pose2d dead_reckoned = truth;
  ScanToMapOdometry::Result r = odo->Add(Scan(world, truth, 30.0, rng), 0.0, {}, truth);
  ASSERT_TRUE(r.valid) << r.reason;
  int valid = 0;
  const int steps = 300;
  for (int k = 1; k <= steps; ++k) {
    truth = Compose(truth, {0.05, 0.0, 0.0175});
    const Pose2d prior{0.055, 0.004, 0.0175 + 0.4 * kPi / 180.0};
    dead_reckoned = Compose(dead_reckoned, prior);
    r = odo->Add(Scan(world, truth, 30.0, rng), 0.1 * k, prior);
    valid += r.valid ? 1 : 0;
  }
  // The first second confirms the first scan's voxels; every scan after it is registered.
  EXPECT_GE(valid, steps - 11);
  const Pose2d err = Between(truth, r.pose);
  const Pose2d prior_err = Between(truth, dead_reckoned);
  std::printf("end error: scan-to-map %.4f m %.3f deg, prior %.3f m %.1f deg\n",
              std::hypot(err.x_m, err.y_m), err.yaw_rad * 180.0 / kPi,
              std::hypot(prior_err.x_m, prior_err.y_m), prior_err.yaw_rad * 180.0 / kPi);
  EXPECT_LT(std::hypot(err.x_m, err.y_m), 0.05);
  EXPECT_LT(std::abs(err.yaw_rad), 0.2 * kPi / 180.0);
  EXPECT_GT(std::hypot(prior_err.x_m, prior_err.y_m), 1.0);
  // The covariance is a proper one and no wider than a few centimetres in a room.
  EXPECT_GT(r.covariance.determinant(), 0.0);
  EXPECT_LT(std::sqrt(r.covariance(0, 0)), 0.05);
  EXPECT_GT(r.min_eigen_ratio, 0.1);
}

// The wheel odometry freezes for five scans and then catches up by the whole motion at once.
TEST(ScanToMapOdometry, KeepsTrackWhenTheWheelOdometryStallsAndCatchesUp) {
  const std::vector<Segment> world = Room();
  std::mt19937 rng(5);
  auto odo = Make();
  Pose2d truth{-4.0, -1.36, 0.0};
  ScanToMapOdometry::Result r = odo->Add(Scan(world, truth, 30.0, rng), 0.0, {}, truth);
  Pose2d frozen_since = truth;
  double worst_m = 0.0;
  for (int k = 1; k <= 60; ++k) {
    const Pose2d before = truth;
    truth = Compose(truth, {0.12, 0.0, 0.04});
    Pose2d prior = Between(before, truth);
    if (k >= 30 && k < 35) {
      prior = {};  // Stalled.
    } else if (k == 35) {
      prior = Between(frozen_since, truth);  // Catches up: five scans of motion in one.
    } else if (k == 29) {
      frozen_since = truth;
    }
    r = odo->Add(Scan(world, truth, 30.0, rng), 0.1 * k, prior);
    const Pose2d err = Between(truth, r.pose);
    worst_m = std::max(worst_m, std::hypot(err.x_m, err.y_m));
  }
  std::printf("worst position error through the stall: %.4f m\n", worst_m);
  EXPECT_LT(worst_m, 0.05);
}

// A path between two facades with lamp posts and bollards every few metres, and a person who
// joins the driving robot and walks 0.6 m beside it at its speed for 20 s: scan to scan the
// person looks still and is the nearest, biggest thing in view; against the map, whose voxels
// the person never stays in, the robot keeps its true speed.
TEST(ScanToMapOdometry, AWalkerBesideTheRobotDoesNotHoldTheOdometryStill) {
  std::vector<Segment> corridor;
  corridor.push_back({{-5.0, -3.0}, {-5.0, 3.0}});
  corridor.push_back({{-5.0, 3.0}, {80.0, 3.0}});
  corridor.push_back({{-5.0, -3.0}, {80.0, -3.0}});
  for (double x = -4.0; x < 80.0; x += 2.5) AddBox(corridor, x, 2.0, x + 0.25, 2.25);
  for (double x = -2.7; x < 80.0; x += 3.0) AddBox(corridor, x, -2.4, x + 0.3, -2.1);
  for (double x = 1.0; x < 80.0; x += 7.0) {
    corridor.push_back({{x, 3.0}, {x + 0.5, 2.6}});  // Entrances and steps in the facades.
    corridor.push_back({{x + 3.0, -3.0}, {x + 3.4, -2.7}});
  }
  std::mt19937 rng(11);
  auto odo = Make();
  auto baseline = IcpMatcher::Create({});
  ASSERT_TRUE(baseline.ok());
  const double speed_mps = 1.2, dt_s = 0.1;
  Pose2d truth{0.0, 0.0, 0.0};
  // The robot drives 3 s on its own; then the walker joins, on its right, for 20 s.
  const int alone = 30, beside = 200;
  auto world_at = [&](const Pose2d& robot, int k) {
    std::vector<Segment> w = corridor;
    if (k >= alone) AddBox(w, robot.x_m + 0.2, -0.95, robot.x_m + 0.6, -0.55);
    return w;
  };
  std::vector<Eigen::Vector2d> previous = Scan(world_at(truth, 0), truth, 10.0, rng);
  odo->Add(previous, 0.0, {}, truth);
  const Pose2d step{speed_mps * dt_s, 0.0, 0.0};
  double s2m_travel = 0.0, s2s_travel = 0.0;
  Pose2d last = truth;
  for (int k = 1; k < alone + beside; ++k) {
    truth = Compose(truth, step);
    const std::vector<Eigen::Vector2d> points = Scan(world_at(truth, k), truth, 10.0, rng);
    // The prior is the robot's own speed estimate, here 20 % low, as a slipping wheel gives.
    const Pose2d prior{0.8 * step.x_m, 0.0, 0.0};
    const ScanToMapOdometry::Result r = odo->Add(points, dt_s * k, prior);
    EXPECT_TRUE(r.valid || r.reason == "building the local map") << k << ": " << r.reason;
    const IcpResult s2s = baseline->Match(previous, points, prior);
    if (k > alone) {  // From the first scan pair that both show the walker.
      s2m_travel += Between(last, r.pose).x_m;
      s2s_travel += s2s.valid ? s2s.reference_from_current.x_m : prior.x_m;
    }
    last = r.pose;
    previous = points;
  }
  const double truth_mps = speed_mps;
  const double s2m_mps = s2m_travel / ((beside - 1) * dt_s);
  const double s2s_mps = s2s_travel / ((beside - 1) * dt_s);
  std::printf("speed over 20 s beside a walker: truth %.3f, scan-to-map %.3f, scan-to-scan %.3f\n",
              truth_mps, s2m_mps, s2s_mps);
  EXPECT_NEAR(s2m_mps, truth_mps, 0.1 * truth_mps);
  // The scene bites: matched scan to scan, the walker holds the speed well below the truth.
  EXPECT_LT(s2s_mps, 0.9 * truth_mps);
}

// A lone 60 m wall 3 m to the left, driven along at 0.8 m/s for 20 m, scans of 10 m range:
// point-to-line costs the same at every offset along it, so standing still scores as well as
// moving on. Below the degeneracy ratio the translation along the wall is the prediction's;
// with the check off the registration is free to slide there.
TEST(ScanToMapOdometry, AlongALoneWallThePredictionHoldsTheWeakDirection) {
  std::vector<Segment> world = {{{-30.0, 3.0}, {30.0, 3.0}}};
  const auto drive = [&](double ratio, int* degenerate) {
    std::mt19937 rng(11);
    ScanToMapOdometry::Options o;
    o.degenerate_eigen_ratio = ratio;
    auto odo = Make(o);
    Pose2d truth{-10.0, 0.0, 0.0};
    ScanToMapOdometry::Result r =
        odo->Add(Scan(world, truth, 10.0, rng, 361, 2.0 * kPi), 0.0, {}, truth);
    *degenerate = 0;
    for (int k = 1; k <= 200; ++k) {
      truth = Compose(truth, {0.1, 0.0, 0.0});
      r = odo->Add(Scan(world, truth, 10.0, rng, 361, 2.0 * kPi), 0.125 * k, {0.1, 0.0, 0.0});
      *degenerate += r.degenerate ? 1 : 0;
    }
    return Between(truth, r.pose);
  };
  int remapped = 0, free_slides = 0;
  const Pose2d held = drive(0.03, &remapped);
  const Pose2d free = drive(0.0, &free_slides);
  std::printf("along a lone wall: end error %.3f m with the prediction along it (%d of 200 scans "
              "degenerate), %.3f m without\n",
              std::hypot(held.x_m, held.y_m), remapped, std::hypot(free.x_m, free.y_m));
  EXPECT_GT(remapped, 180);
  EXPECT_EQ(free_slides, 0);
  EXPECT_GT(std::hypot(free.x_m, free.y_m), 1.0);  // what the check is for
  EXPECT_LT(std::hypot(held.x_m, held.y_m), 0.05);
  EXPECT_LT(std::abs(held.y_m), 0.02);  // across the wall the match still holds
}

TEST(ScanToMapOdometry, TooFewPointsKeepThePredictionWithAReason) {
  const std::vector<Segment> world = Room();
  std::mt19937 rng(1);
  auto odo = Make();
  const Pose2d start{-4.0, -1.36, 0.0};
  ASSERT_TRUE(odo->Add(Scan(world, start, 30.0, rng), 0.0, {}, start).valid);
  const std::vector<Eigen::Vector2d> few = {{1.0, 0.0}, {1.0, 0.1}, {std::nan(""), 0.0}};
  const ScanToMapOdometry::Result r = odo->Add(few, 0.1, {0.1, 0.0, 0.01});
  EXPECT_FALSE(r.valid);
  EXPECT_NE(r.reason.find("too few points"), std::string::npos) << r.reason;
  EXPECT_NEAR(r.pose.x_m, start.x_m + 0.1, 1e-12);
  EXPECT_NEAR(r.pose.yaw_rad, 0.01, 1e-12);
  // A non-finite prediction is refused, not propagated.
  const ScanToMapOdometry::Result nan_prior =
      odo->Add(Scan(world, start, 30.0, rng), 0.2, {std::nan(""), 0.0, 0.0});
  EXPECT_FALSE(nan_prior.valid);
  EXPECT_TRUE(std::isfinite(nan_prior.pose.x_m));
  // Reset starts a new map at the given pose.
  odo->Reset();
  EXPECT_EQ(odo->scans(), 0);
  const ScanToMapOdometry::Result again =
      odo->Add(Scan(world, start, 30.0, rng), 0.3, {}, Pose2d{1.0, 2.0, 0.5});
  EXPECT_TRUE(again.valid);
  EXPECT_DOUBLE_EQ(again.pose.x_m, 1.0);
}

// Two laps of a 2.9 m circle round the room's centre box, with wheel odometry whose yaw drifts
// 0.4 deg a scan: the second lap's keyframes close loops onto the first's, and the optimised
// graph stays as close to the truth as the odometry (a false closure would bend it).
TEST(LidarSlam, ClosesTheLoopOnASecondLap) {
  const std::vector<Segment> world = Room();
  std::mt19937 rng(9);
  LidarSlam::Options o;
  o.loop_min_age_s = 10.0;
  auto slam_made = LidarSlam::Create(o);
  ASSERT_TRUE(slam_made.ok()) << slam_made.status().ToString();
  LidarSlam& slam = **slam_made;
  auto odo = Make();
  Pose2d truth{-4.0, -1.36, 0.0};
  std::vector<Pose2d> truths;
  std::vector<Pose2d> odo_poses;
  const int scans = 720;  // 72 s at 0.5 m/s: two laps of 18.2 m.
  for (int k = 0; k < scans; ++k) {
    const Pose2d before = truth;
    if (k > 0) truth = Compose(truth, {0.05, 0.0, 0.0175});
    const Pose2d step = Between(before, truth);
    const Pose2d prior{step.x_m * 1.05, step.y_m, step.yaw_rad + (k > 0 ? 0.4 * kPi / 180.0 : 0.0)};
    const std::vector<Eigen::Vector2d> points = Scan(world, truth, 30.0, rng);
    slam.Add(points, 0.1 * k, prior, truth);
    odo_poses.push_back(odo->Add(points, 0.1 * k, prior, truth).pose);
    truths.push_back(truth);
  }
  const std::vector<Pose2d> poses = slam.Finish();
  ASSERT_EQ(poses.size(), truths.size());
  const LidarSlam::Stats st = slam.stats();
  std::printf("slam: %d keyframes, %d closures of %d tried\n", st.keyframes, st.loop_closures,
              st.loop_candidates);
  EXPECT_GT(st.loop_closures, 0);
  double slam_worst = 0.0, odo_worst = 0.0;
  for (size_t i = 0; i < poses.size(); ++i) {
    slam_worst = std::max(slam_worst, std::hypot(poses[i].x_m - truths[i].x_m,
                                                 poses[i].y_m - truths[i].y_m));
    odo_worst = std::max(odo_worst, std::hypot(odo_poses[i].x_m - truths[i].x_m,
                                               odo_poses[i].y_m - truths[i].y_m));
  }
  std::printf("worst position error: slam %.3f m, odometry %.3f m\n", slam_worst, odo_worst);
  EXPECT_LT(slam_worst, 0.05);
  EXPECT_LE(slam_worst, odo_worst + 0.01);
}

TEST(LidarSlam, RejectsBadOptions) {
  LidarSlam::Options o;
  o.keyframe_distance_m = 0.0;
  EXPECT_FALSE(LidarSlam::Create(o).ok());
  o = {};
  o.loop_min_goodness = 2.0;
  EXPECT_FALSE(LidarSlam::Create(o).ok());
  o = {};
  o.odometry.voxel_size_m = -1.0;
  EXPECT_FALSE(LidarSlam::Create(o).ok());
  EXPECT_TRUE(LidarSlam::Create({}).ok());
}

TEST(ScanToMapOdometry, RejectsBadOptions) {
  ScanToMapOdometry::Options o;
  o.voxel_size_m = 0.0;
  EXPECT_FALSE(ScanToMapOdometry::Create(o).ok());
  o = {};
  o.max_points_per_voxel = 0;
  EXPECT_FALSE(ScanToMapOdometry::Create(o).ok());
  o = {};
  o.initial_threshold_m = std::nan("");
  EXPECT_FALSE(ScanToMapOdometry::Create(o).ok());
  o = {};
  o.static_min_span_s = -1.0;
  EXPECT_FALSE(ScanToMapOdometry::Create(o).ok());
  EXPECT_TRUE(ScanToMapOdometry::Create({}).ok());
}

}  // namespace
}  // namespace autopilot::estimation
