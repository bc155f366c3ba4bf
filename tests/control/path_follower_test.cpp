#include "autopilot/control/path_follower.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <vector>

#include "autopilot/sim/vehicle.hpp"

namespace autopilot::control {
namespace {

constexpr double kDt = 0.02;  // 50 Hz

struct DriveRun {
  double max_cross_track_m = 0.0;  // after the first metre
  double max_accel_mps2 = 0.0;     // of the speed command
  double max_decel_mps2 = 0.0;
  double max_jerk_mps3 = 0.0;
  double max_speed_mps = 0.0;
  double final_distance_m = 1e9;  // car to the path's end
  double overshoot_m = -1e9;      // car past the end along the final direction (max over time)
  bool arrived = false;
  double time_s = 0.0;
};

// Drives the sim vehicle (kinematic bicycle, servo slew 3 rad/s, motor lag 0.25 s) along the
// path with the follower at 50 Hz until it arrives or time runs out.
DriveRun Drive(const std::vector<Eigen::Vector2d>& path, const sim::VehicleState& start,
               const PathFollower::Options& options = {},
               const std::function<FollowerObstacle(const sim::VehicleState&)>& obstacle = nullptr,
               double max_time_s = 60.0) {
  auto created = PathFollower::Create(options);
  EXPECT_TRUE(created.ok());
  PathFollower follower = std::move(created).value();
  follower.SetPath(path);
  sim::Vehicle car(sim::VehicleOptions{}, start);
  DriveRun run;
  double prev_speed = 0.0;
  double prev_accel = 0.0;
  double travelled = 0.0;
  const Eigen::Vector2d end = path.back();
  const Eigen::Vector2d end_dir = (path.back() - path[path.size() - 2]).normalized();
  for (int k = 0; run.time_s < max_time_s; ++k) {
    const sim::VehicleState& s = car.state();
    const FollowerObstacle obs = obstacle ? obstacle(s) : FollowerObstacle{};
    const FollowerOutput out = follower.Update({s.x_m, s.y_m, s.yaw_rad, s.speed_mps}, obs, kDt);
    if (travelled > 1.0)
      run.max_cross_track_m = std::max(run.max_cross_track_m, std::abs(out.cross_track_m));
    const double accel = (out.speed_mps - prev_speed) / kDt;
    run.max_accel_mps2 = std::max(run.max_accel_mps2, accel);
    run.max_decel_mps2 = std::max(run.max_decel_mps2, -accel);
    if (k > 0) run.max_jerk_mps3 = std::max(run.max_jerk_mps3, std::abs(accel - prev_accel) / kDt);
    prev_speed = out.speed_mps;
    prev_accel = accel;
    run.max_speed_mps = std::max(run.max_speed_mps, out.speed_mps);
    const double x0 = s.x_m;
    const double y0 = s.y_m;
    car.Step({out.speed_mps, out.steering_rad}, kDt);
    travelled += std::hypot(car.state().x_m - x0, car.state().y_m - y0);
    run.time_s += kDt;
    const Eigen::Vector2d pos(car.state().x_m, car.state().y_m);
    if (out.distance_to_goal_m < 1.0) {
      run.overshoot_m = std::max(run.overshoot_m, (pos - end).dot(end_dir));
    }
    if (out.arrived) {
      run.arrived = true;
      break;
    }
  }
  run.final_distance_m = (Eigen::Vector2d(car.state().x_m, car.state().y_m) - end).norm();
  return run;
}

void Print(const char* name, const DriveRun& r) {
  std::printf(
      "[ follower ] %-8s cross-track max %.3f m, accel %.2f / decel %.2f m/s^2, jerk %.2f "
      "m/s^3, top %.2f m/s, stop %.3f m from the goal, overshoot %.3f m, %.1f s\n",
      name, r.max_cross_track_m, r.max_accel_mps2, r.max_decel_mps2, r.max_jerk_mps3,
      r.max_speed_mps, r.final_distance_m, r.overshoot_m, r.time_s);
}

// The limits every run must respect, with float slack.
void ExpectLimitsAndStop(const DriveRun& r, const PathFollower::Options& o) {
  EXPECT_TRUE(r.arrived);
  EXPECT_LE(r.max_accel_mps2, o.max_accel_mps2 + 1e-6);
  EXPECT_LE(r.max_decel_mps2, o.max_decel_mps2 + 1e-6);
  EXPECT_LE(r.max_jerk_mps3, o.max_jerk_mps3 + 1e-6);
  EXPECT_LE(r.max_speed_mps, o.max_speed_mps + 1e-9);
  // Stops at the goal: within 0.10 m of it, never more than 0.02 m past it.
  EXPECT_LT(r.final_distance_m, 0.10);
  EXPECT_LT(r.overshoot_m, 0.02);
}

std::vector<Eigen::Vector2d> Sample(const std::function<Eigen::Vector2d(double)>& f, double t0,
                                    double t1, int n) {
  std::vector<Eigen::Vector2d> path;
  for (int i = 0; i <= n; ++i) path.push_back(f(t0 + (t1 - t0) * i / n));
  return path;
}

TEST(PathFollowerTest, StraightLine) {
  const PathFollower::Options o;
  const auto path = Sample([](double t) { return Eigen::Vector2d(t, 0.0); }, 0.0, 10.0, 40);
  const DriveRun r = Drive(path, {0.0, 0.0, 0.0});
  Print("straight", r);
  ExpectLimitsAndStop(r, o);
  EXPECT_LT(r.max_cross_track_m, 0.01);
  EXPECT_NEAR(r.max_speed_mps, o.max_speed_mps, 1e-9);  // it reaches cruise on 10 m
}

TEST(PathFollowerTest, StraightLineFromAnOffsetConverges) {
  const PathFollower::Options o;
  const auto path = Sample([](double t) { return Eigen::Vector2d(t, 0.0); }, 0.0, 12.0, 48);
  // 0.3 m left of the line: within 0.10 m of it after the first metre.
  const DriveRun r = Drive(path, {0.0, 0.3, 0.0});
  Print("offset", r);
  ExpectLimitsAndStop(r, o);
  EXPECT_LT(r.max_cross_track_m, 0.10);
}

// A path that starts the other way (the route leaves behind the car): it turns round at full
// lock, not on the wide circle pure pursuit drives when its target is dead behind, and arrives.
TEST(PathFollowerTest, PathBehindTheCarTurnsRoundAtFullLock) {
  const PathFollower::Options o;
  const auto path = Sample([](double t) { return Eigen::Vector2d(-t, 0.0); }, 0.0, 12.0, 48);
  auto created = PathFollower::Create(o);
  ASSERT_TRUE(created.ok());
  PathFollower f = std::move(created).value();
  f.SetPath(path);
  const FollowerOutput first = f.Update({0.0, 0.0, 0.0, 0.0}, {}, kDt);
  EXPECT_NEAR(std::abs(first.steering_rad), o.max_steering_rad, 1e-9);
  const DriveRun r = Drive(path, {0.0, 0.0, 0.0}, o, nullptr, 60.0);
  Print("behind", r);
  EXPECT_TRUE(r.arrived);
  EXPECT_LT(r.final_distance_m, 0.10);
  EXPECT_LT(r.time_s, 30.0);  // 12 m and a half turn of ~1 m radius
}

TEST(PathFollowerTest, Circle) {
  const PathFollower::Options o;
  const double radius = 2.0;
  // One and a quarter turns counter-clockwise, starting at (0, -2) heading east.
  const auto path =
      Sample([&](double a) { return Eigen::Vector2d(radius * std::cos(a), radius * std::sin(a)); },
             -0.5 * std::numbers::pi, 2.0 * std::numbers::pi, 200);
  const DriveRun r = Drive(path, {0.0, -radius, 0.0});
  Print("circle", r);
  ExpectLimitsAndStop(r, o);
  // Pure pursuit cuts inside by about L_d^2 / (2 R); L_d <= 0.6 m here.
  EXPECT_LT(r.max_cross_track_m, 0.05);
  // Lateral acceleration bound: v <= sqrt(0.8 * 2) = 1.26 m/s does not bind at 1 m/s cruise.
  EXPECT_GT(r.max_speed_mps, 0.9);
}

TEST(PathFollowerTest, SCurve) {
  PathFollower::Options o;
  o.max_speed_mps = 1.5;
  // y = 1.2 sin(2 pi x / 8): curvature up to 1.2 (2 pi / 8)^2 = 0.74 1/m, so the lateral
  // acceleration limit (0.8 m/s^2) slows the car to about 1.04 m/s in the bends.
  const auto path = Sample(
      [](double x) { return Eigen::Vector2d(x, 1.2 * std::sin(2.0 * std::numbers::pi * x / 8.0)); },
      0.0, 16.0, 320);
  const double yaw0 = std::atan(1.2 * 2.0 * std::numbers::pi / 8.0);
  const DriveRun r = Drive(path, {0.0, 0.0, yaw0}, o);
  Print("s-curve", r);
  ExpectLimitsAndStop(r, o);
  EXPECT_LT(r.max_cross_track_m, 0.08);
}

TEST(PathFollowerTest, SlowsAndStopsBeforeAnObstacle) {
  const PathFollower::Options o;  // stop_distance_m 0.4
  const auto path = Sample([](double t) { return Eigen::Vector2d(t, 0.0); }, 0.0, 20.0, 80);
  // A box at x = 6; the footprint's front is 0.355 m ahead of the rear axle.
  const double box_x = 6.0;
  double min_gap = 1e9;
  double speed_at_3m = -1.0;
  const DriveRun r = Drive(
      path, {0.0, 0.0, 0.0}, o,
      [&](const sim::VehicleState& s) {
        FollowerObstacle obs;
        obs.distance_m = box_x - (s.x_m + 0.355);
        min_gap = std::min(min_gap, obs.distance_m);
        if (speed_at_3m < 0.0 && obs.distance_m < 3.0) speed_at_3m = s.speed_mps;
        return obs;
      },
      15.0);
  std::printf("[ follower ] obstacle: smallest gap %.3f m, speed 3 m before it %.2f m/s\n", min_gap,
              speed_at_3m);
  EXPECT_FALSE(r.arrived);
  EXPECT_GT(min_gap, 0.35);  // stops at stop_distance_m (the actuator lag allowed for)
  EXPECT_LT(min_gap, 0.45);
  // Time-to-collision 1.5 s: at 3 m (2.6 m of room) at most 1.73 m/s, and the comfort braking
  // profile sqrt(2 * 0.6 * 2.6) = 1.77 m/s; cruise is 1 m/s, so not slowed yet.
  EXPECT_GT(speed_at_3m, 0.9);
  EXPECT_LE(r.max_jerk_mps3, o.max_jerk_mps3 + 1e-6);
}

TEST(PathFollowerTest, ApproachingObstacleLowersTheSpeedByTimeToCollision) {
  auto follower = PathFollower::Create({});
  ASSERT_TRUE(follower.ok());
  follower->SetPath(Sample([](double t) { return Eigen::Vector2d(t, 0.0); }, 0.0, 50.0, 100));
  FollowerObstacle obs;
  obs.distance_m = 2.0;
  obs.closing_speed_mps = 0.8;
  const FollowerOutput out = follower->Update({0.0, 0.0, 0.0, 0.0}, obs, kDt);
  // (2.0 - 0.4) / 1.5 - 0.8 = 0.267 m/s: below sqrt(2 * 0.6 * 1.6) = 1.39 m/s.
  EXPECT_EQ(out.limit, "ttc");
  EXPECT_NEAR(out.target_speed_mps, 1.6 / 1.5 - 0.8, 1e-9);
}

// Something within slow_clearance_m of the front (a pedestrian beside the way): the target
// falls linearly to slow_speed_mps at stop_distance_m; nothing near, no limit.
TEST(PathFollowerTest, ObstacleProximityLowersTheSpeedLinearly) {
  PathFollower::Options o;  // max 1.0, stop 0.4, slow_clearance 1.5, slow_speed 0.3
  auto follower = PathFollower::Create(o);
  ASSERT_TRUE(follower.ok());
  follower->SetPath(Sample([](double t) { return Eigen::Vector2d(t, 0.0); }, 0.0, 50.0, 100));
  const auto target = [&](double clearance_m) {
    FollowerObstacle obs;
    obs.clearance_m = clearance_m;
    return follower->Update({0.0, 0.0, 0.0, 0.0}, obs, kDt);
  };
  FollowerOutput out = target(0.95);  // half-way: 0.3 + 0.7 * 0.5
  EXPECT_EQ(out.limit, "proximity");
  EXPECT_NEAR(out.target_speed_mps, 0.65, 1e-9);
  out = target(0.2);  // inside the stop distance: the slow speed (the arc check stops the car)
  EXPECT_NEAR(out.target_speed_mps, o.slow_speed_mps, 1e-9);
  out = target(1.6);
  EXPECT_EQ(out.limit, "max");
  EXPECT_NEAR(out.target_speed_mps, o.max_speed_mps, 1e-9);
  o.slow_clearance_m = 0.0;  // off
  auto off = PathFollower::Create(o);
  ASSERT_TRUE(off.ok());
  off->SetPath(Sample([](double t) { return Eigen::Vector2d(t, 0.0); }, 0.0, 50.0, 100));
  FollowerObstacle near;
  near.clearance_m = 0.5;
  EXPECT_EQ(off->Update({0.0, 0.0, 0.0, 0.0}, near, kDt).limit, "max");
  o.slow_speed_mps = 2.0;  // above max_speed_mps
  EXPECT_FALSE(PathFollower::Create(o).ok());
}

TEST(PathFollowerTest, NoPathOrBadInputStops) {
  auto follower = PathFollower::Create({});
  ASSERT_TRUE(follower.ok());
  FollowerOutput out = follower->Update({0.0, 0.0, 0.0, 0.0}, {}, kDt);
  EXPECT_EQ(out.speed_mps, 0.0);
  EXPECT_EQ(out.limit, "no path");
  follower->SetPath({{0.0, 0.0}, {5.0, 0.0}});
  out = follower->Update({std::nan(""), 0.0, 0.0, 0.0}, {}, kDt);
  EXPECT_EQ(out.limit, "bad input");
  out = follower->Update({0.0, 0.0, 0.0, 0.0}, {}, 0.0);
  EXPECT_EQ(out.limit, "bad input");
  out = follower->Update({0.0, 0.0, 0.0, 0.0}, {}, kDt);
  EXPECT_GT(out.speed_mps, 0.0);
  PathFollower::Options bad;
  bad.comfort_decel_mps2 = 2.0;  // above max_decel_mps2
  EXPECT_NE(bad.Validate().message().find("comfort_decel_mps2"), std::string::npos);
  bad = {};
  bad.wheelbase_m = 0.0;
  EXPECT_FALSE(PathFollower::Create(bad).ok());
}

}  // namespace
}  // namespace autopilot::control
