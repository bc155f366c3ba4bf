#include "autopilot/estimation/lidar_odometry.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <random>
#include <vector>

namespace autopilot::estimation {
namespace {

constexpr double kPi = std::numbers::pi;

struct Wall {
  Eigen::Vector2d a, b;
};

// An 8 m x 6 m room with two pillars: well constrained in every direction.
std::vector<Wall> RoomWorld() {
  std::vector<Wall> w;
  auto box = [&w](double x0, double y0, double x1, double y1) {
    w.push_back({{x0, y0}, {x1, y0}});
    w.push_back({{x1, y0}, {x1, y1}});
    w.push_back({{x1, y1}, {x0, y1}});
    w.push_back({{x0, y1}, {x0, y0}});
  };
  box(-3.0, -2.5, 5.0, 3.5);
  box(1.0, 1.0, 1.5, 1.6);
  box(-1.8, -1.5, -1.2, -0.7);
  return w;
}

// A corridor 2 m wide and 60 m long with featureless walls: nothing constrains x.
std::vector<Wall> CorridorWorld() {
  return {{{-30.0, -1.0}, {30.0, -1.0}}, {{-30.0, 1.0}, {30.0, 1.0}}};
}

std::optional<double> Cast(const std::vector<Wall>& world, const Eigen::Vector2d& o,
                           const Eigen::Vector2d& d, double max_range) {
  std::optional<double> best;
  for (const Wall& w : world) {
    const Eigen::Vector2d e = w.b - w.a;
    const double den = d.x() * e.y() - d.y() * e.x();
    if (std::abs(den) < 1e-12) continue;
    const Eigen::Vector2d q = w.a - o;
    const double t = (q.x() * e.y() - q.y() * e.x()) / den;
    const double s = (q.x() * d.y() - q.y() * d.x()) / den;
    if (t > 1e-6 && t < max_range && s >= 0.0 && s <= 1.0 && (!best || t < *best)) best = t;
  }
  return best;
}



// A constant-velocity robot; scans like the X4 (360 samples over 140 ms, each with its time).
struct Robot {
  Pose2d start;
  double v = 0.5, w = 0.3;
  Pose2d At(double t_s) const { return Compose(start, LidarOdometry::Arc(v, w, t_s)); }
};

LidarScan MakeScan(const std::vector<Wall>& world, const Robot& robot, int64_t t_end_us,
                   double noise_m, std::mt19937& rng, int beams = 360) {
  std::normal_distribution<double> n(0.0, noise_m);
  LidarScan scan;
  scan.t_us = t_end_us;
  const int64_t revolution_us = 140000;
  for (int i = 0; i < beams; ++i) {
    const int64_t t = t_end_us - revolution_us + (revolution_us * (i + 1)) / beams;
    const Pose2d p = robot.At(static_cast<double>(t) * 1e-6);
    const double bearing = 2 * kPi * i / beams;
    const double a = p.yaw_rad + bearing;
    const auto r = Cast(world, {p.x_m, p.y_m}, {std::cos(a), std::sin(a)}, 10.0);
    if (!r) continue;
    const double rr = *r + n(rng);
    scan.points.push_back({rr * std::cos(bearing), rr * std::sin(bearing), t});
  }
  return scan;
}

std::unique_ptr<LidarOdometry> Make(const LidarOdometry::Options& o = {}) {
  auto lo = LidarOdometry::Create(o);
  EXPECT_TRUE(lo.ok()) << lo.status().ToString();
  return std::move(lo).value();
}

TEST(LidarOdometry, DeskewUndoesTheMotionDuringTheRevolution) {
  std::mt19937 rng(1);
  Robot robot{{0.5, 0.2, 0.3}, 1.0, 1.0};
  const LidarScan moving = MakeScan(RoomWorld(), robot, 1000000, 0.0, rng);
  // Ground truth: every point seen from the pose at the scan's reference time.
  const Pose2d ref = robot.At(1.0);
  double err_deskew = 0.0, err_raw = 0.0;
  const MotionPrior prior{true, robot.v, robot.w};
  const std::vector<Eigen::Vector2d> fixed = LidarOdometry::Deskew(moving, prior);
  const std::vector<Eigen::Vector2d> raw = LidarOdometry::Deskew(moving, MotionPrior{});
  for (size_t i = 0; i < moving.points.size(); ++i) {
    const Pose2d at = robot.At(static_cast<double>(moving.points[i].t_us) * 1e-6);
    const Pose2d ref_from_at = Between(ref, at);
    const Pose2d p = Compose(ref_from_at, {moving.points[i].x_m, moving.points[i].y_m, 0.0});
    err_deskew = std::max(err_deskew, (fixed[i] - Eigen::Vector2d(p.x_m, p.y_m)).norm());
    err_raw = std::max(err_raw, (raw[i] - Eigen::Vector2d(p.x_m, p.y_m)).norm());
  }
  EXPECT_LT(err_deskew, 1e-9);
  EXPECT_GT(err_raw, 0.1);  // 1 m/s and 1 rad/s over 140 ms: a skew worth removing.
}

TEST(LidarOdometry, FromRevolutionTimesEachSample) {
  const std::vector<double> angle = {0.0, kPi / 2, kPi, 1.0, 2.0};
  const std::vector<double> range = {1.0, 2.0, 0.0, std::nan(""), 3.0};
  const LidarScan s = LidarOdometry::FromRevolution(angle, range, 1000000, 1140000);
  EXPECT_EQ(s.t_us, 1140000);
  ASSERT_EQ(s.points.size(), 3u);  // Zero and NaN ranges dropped.
  EXPECT_EQ(s.points[0].t_us, 1000000);
  EXPECT_EQ(s.points[1].t_us, 1035000);
  EXPECT_EQ(s.points[2].t_us, 1140000);
  EXPECT_NEAR(s.points[1].x_m, 0.0, 1e-12);
  EXPECT_NEAR(s.points[1].y_m, 2.0, 1e-12);
  EXPECT_NEAR(s.points[2].x_m, 3.0 * std::cos(2.0), 1e-12);
}

TEST(LidarOdometry, RoomTrajectoryFollowsTruthAndIsNotDegenerate) {
  std::mt19937 rng(2);
  Robot robot{{0.0, 0.0, 0.2}, 0.5, 0.3};
  auto lo = Make();
  Pose2d sum;
  int valid = 0, keyscans = 0;
  double min_ratio = 1.0;
  double nees_sum = 0.0;  // Of the increments against truth: ~3 when the covariance is honest.
  const int64_t period_us = 142857;  // 7 Hz.
  int64_t first_t = 0, last_t = 0;
  for (int k = 1; k <= 28; ++k) {  // 4 s.
    const int64_t t = k * period_us;
    const LidarScan scan = MakeScan(RoomWorld(), robot, t, 0.01, rng);
    // A prior 20 % off in speed and yaw rate, as an EKF early on might give.
    const LidarOdometryResult r = lo->Process(scan, {true, 0.8 * robot.v, 1.2 * robot.w});
    if (r.new_keyscan) ++keyscans;
    if (!r.valid) {
      EXPECT_EQ(k, 1) << r.reason;
      first_t = t;
      continue;
    }
    ++valid;
    EXPECT_FALSE(r.degenerate);
    min_ratio = std::min(min_ratio, r.min_eigen_ratio);
    EXPECT_EQ(r.increment.t0_us, last_t == 0 ? first_t : last_t);
    last_t = r.increment.t1_us;
    {
      const Pose2d tr = Between(robot.At(static_cast<double>(r.increment.t0_us) * 1e-6),
                                robot.At(static_cast<double>(r.increment.t1_us) * 1e-6));
      const Eigen::Vector3d err(r.increment.dx_m - tr.x_m, r.increment.dy_m - tr.y_m,
                                std::remainder(r.increment.dyaw_rad - tr.yaw_rad, 2 * kPi));
      nees_sum += err.dot(r.increment.covariance.ldlt().solve(err));
    }
    sum = Compose(sum, {r.increment.dx_m, r.increment.dy_m, r.increment.dyaw_rad});
    EXPECT_TRUE(r.increment.covariance.allFinite());
    EXPECT_GT(r.increment.covariance.eigenvalues().real().minCoeff(), 0.0);
  }
  const Pose2d truth = Between(robot.At(static_cast<double>(first_t) * 1e-6),
                               robot.At(static_cast<double>(last_t) * 1e-6));
  std::printf(
      "room: 4 s, %d increments, %d keyscans, error %.3f m %.4f rad, min eigen ratio %.2f, "
      "increment NEES %.1f\n",
      valid, keyscans, std::hypot(sum.x_m - truth.x_m, sum.y_m - truth.y_m),
      std::abs(std::remainder(sum.yaw_rad - truth.yaw_rad, 2 * kPi)), min_ratio, nees_sum / valid);
  EXPECT_EQ(valid, 27);
  EXPECT_GE(keyscans, 3);  // 2 m and 1.2 rad travelled: keyscans every 0.5 m / 0.35 rad.
  // Point-to-point ICP on 1-degree beams with 1 cm noise: ~2 % of distance, ~1 % of the turn.
  EXPECT_NEAR(sum.x_m, truth.x_m, 0.08);
  EXPECT_NEAR(sum.y_m, truth.y_m, 0.08);
  EXPECT_NEAR(std::remainder(sum.yaw_rad - truth.yaw_rad, 2 * kPi), 0.0, 0.02);
  EXPECT_GT(min_ratio, 0.1);
  // The increments' covariance is honest or conservative (3 would be exact; measured 1.5).
  EXPECT_GT(nees_sum / valid, 0.3);
  EXPECT_LT(nees_sum / valid, 6.0);
}

TEST(LidarOdometry, CorridorIsDegenerateAlongTheCorridor) {
  std::mt19937 rng(3);
  Robot robot{{0.0, 0.0, 0.0}, 1.0, 0.0};
  const int64_t period_us = 142857;
  auto lo = Make();
  const LidarOdometryResult first =
      lo->Process(MakeScan(CorridorWorld(), robot, period_us, 0.01, rng), {true, 0.8, 0.0});
  ASSERT_FALSE(first.valid);
  ASSERT_TRUE(first.new_keyscan);
  // The prior says 0.8 m/s; truth is 1.0 m/s: ICP cannot tell along x.
  const LidarOdometryResult r =
      lo->Process(MakeScan(CorridorWorld(), robot, 2 * period_us, 0.01, rng), {true, 0.8, 0.0});
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_TRUE(r.degenerate);
  EXPECT_LT(r.min_eigen_ratio, LidarOdometry::Options{}.degenerate_eigen_ratio);
  EXPECT_GT(std::abs(r.weak_direction.x()), 0.99);  // Along the corridor.
  const Eigen::Matrix3d& c = r.increment.covariance;
  EXPECT_GT(c(0, 0), 0.9);   // ~ degenerate_stddev_m^2 along x.
  EXPECT_LT(c(1, 1), 0.01);  // Across the corridor it is still well known.
  EXPECT_LT(c(2, 2), 1e-3);
  // Across the corridor and in yaw the match is right; along it the prior's 0.114 m is used.
  EXPECT_NEAR(r.increment.dy_m, 0.0, 0.02);
  EXPECT_NEAR(r.increment.dyaw_rad, 0.0, 0.01);
  EXPECT_NEAR(r.increment.dx_m, 0.8 * 0.142857, 0.02);

  LidarOdometry::Options strict;
  strict.reject_degenerate = true;
  auto lo2 = Make(strict);
  lo2->Process(MakeScan(CorridorWorld(), robot, period_us, 0.01, rng), {true, 0.8, 0.0});
  const LidarOdometryResult r2 =
      lo2->Process(MakeScan(CorridorWorld(), robot, 2 * period_us, 0.01, rng), {true, 0.8, 0.0});
  EXPECT_FALSE(r2.valid);
  EXPECT_TRUE(r2.degenerate);
  EXPECT_NE(r2.reason.find("degenerate"), std::string::npos) << r2.reason;
}

// Scan-to-map: a failed match adds nothing to the local map, so a map the robot has left
// behind would fail every scan after it. A drive at 1 m/s out of a walled yard, across 30 m
// of open ground (a few returns a scan within the X4's 10 m), into a hall: the first scans in the hall
// find nothing of the old map, start a new one, and after its first second match again.
TEST(LidarOdometry, ScanToMapStartsAgainWhereItsMapNoLongerExplainsTheScan) {
  std::mt19937 rng(9);
  LidarOdometry::Options o;
  o.matcher = LidarOdometry::Matcher::kScanToMap;
  auto lo = Make(o);
  const std::vector<Wall> world = {
      // The yard: a back wall and two side walls open to +x, a post inside.
      {{-3.0, -2.0}, {-3.0, 2.0}}, {{-3.0, -2.0}, {3.0, -2.0}}, {{-3.0, 2.0}, {3.0, 2.0}},
      {{1.0, 1.0}, {1.4, 1.0}}, {{1.4, 1.0}, {1.4, 1.4}},
      // The hall, from x = 45 m: side walls 2.5 m off the path and a pillar off its axis.
      {{45.0, -2.5}, {60.0, -2.5}}, {{45.0, 2.5}, {60.0, 2.5}}, {{52.0, 0.9}, {52.6, 0.9}},
      {{52.6, 0.9}, {52.6, 1.5}}, {{52.6, 1.5}, {52.0, 1.5}}, {{52.0, 1.5}, {52.0, 0.9}}};
  // Across the open ground a row of thin posts 6 m off the path: a few returns a scan, too few
  // to match, so the scans keep coming (no gap that would restart the map anyway).
  std::vector<Wall> with_posts = world;
  for (double px = 6.0; px < 44.0; px += 4.0) with_posts.push_back({{px, -6.0}, {px + 0.15, -6.0}});
  Robot robot{{0.0, 0.0, 0.0}, 1.0, 0.0};
  int valid_yard = 0, valid_hall = 0, restarts_hall = 0, hall = 0;
  for (int k = 1; k <= 350; ++k) {  // 50 s
    const int64_t t = 143000 * k;
    const double x = robot.At(static_cast<double>(t) * 1e-6).x_m;
    const LidarOdometryResult r =
        lo->Process(MakeScan(with_posts, robot, t, 0.01, rng), {true, 1.0, 0.0});
    if (x < 8.0) valid_yard += r.valid ? 1 : 0;
    if (x > 40.0) {
      ++hall;
      valid_hall += r.valid ? 1 : 0;
      restarts_hall += r.new_keyscan ? 1 : 0;
    }
  }
  std::printf("scan-to-map: %d valid in the yard, %d of the %d scans past x = 40 m in the hall's "
              "view, %d new maps there\n",
              valid_yard, valid_hall, hall, restarts_hall);
  EXPECT_GE(valid_yard, 40);
  EXPECT_GE(restarts_hall, 1);
  EXPECT_GE(valid_hall, 50);
}

TEST(LidarOdometry, OpenSpaceAndBadScansAreRejected) {
  std::mt19937 rng(4);
  auto lo = Make();
  // One short wall in range: too few points for ICP.
  const std::vector<Wall> open = {{{3.0, -0.2}, {3.0, 0.2}}};
  Robot robot{{0.0, 0.0, 0.0}, 0.5, 0.0};
  lo->Process(MakeScan(open, robot, 100000, 0.01, rng), {true, 0.5, 0.0});
  const LidarOdometryResult r =
      lo->Process(MakeScan(open, robot, 240000, 0.01, rng), {true, 0.5, 0.0});
  EXPECT_FALSE(r.valid);
  EXPECT_NE(r.reason.find("too few points"), std::string::npos) << r.reason;

  EXPECT_FALSE(lo->Process(LidarScan{}, {}).valid);
  LidarScan nan_scan;
  nan_scan.t_us = 400000;
  nan_scan.points.push_back({std::nan(""), 1.0, 400000});
  EXPECT_EQ(lo->Process(nan_scan, {}).reason, "empty scan");
  LidarOdometry::Options bad;
  bad.keyscan_distance_m = -1.0;
  EXPECT_FALSE(LidarOdometry::Create(bad).ok());
}

}  // namespace
}  // namespace autopilot::estimation
