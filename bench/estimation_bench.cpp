// ICP time per scan for 360- and 720-point scans (MRPT CICP through IcpMatcher), scan-to-map
// odometry against it on the same drive, the lidar
// odometry's time per scan (deskew + ICP + degeneracy check), the landmark EKF's predict and update
// cost, and the robot EKF's (MRPT CKalmanFilterCapable) cost per input: IMU predict, each update,
// and late inputs that re-propagate the history. Prints p50/p99/max; not a test: usage
// `estimation_bench [runs]`.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "autopilot/estimation/icp_matcher.hpp"
#include "autopilot/estimation/landmark_ekf.hpp"
#include "autopilot/estimation/lidar_odometry.hpp"
#include "autopilot/estimation/map_matcher.hpp"
#include "autopilot/estimation/robot_ekf.hpp"
#include "autopilot/estimation/scan_to_map.hpp"
#include "bench_geometry.hpp"

namespace {

using namespace autopilot::estimation;
using Clock = std::chrono::steady_clock;

// A lidar in a 10 x 7 m room with two boxes: `n` beams over 360 deg from `pose`.
std::vector<Eigen::Vector2d> RoomScan(int n, double x, double y, double yaw, std::mt19937_64* rng) {
  using Seg = autopilot::bench::Segment;
  const Seg walls[] = {{-5, -3.5, 5, -3.5}, {5, -3.5, 5, 3.5}, {5, 3.5, -5, 3.5},
                       {-5, 3.5, -5, -3.5}, {1, 1, 2, 1},      {2, 1, 2, 2},
                       {-3, -2, -2.5, -1}};
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < n; ++i) {
    const double a = yaw + 2 * M_PI * i / n;
    const double dx = std::cos(a);
    const double dy = std::sin(a);
    double best = 1e9;
    for (const Seg& s : walls) {
      best = std::min(best, autopilot::bench::RayToSegmentM(x, y, dx, dy, s));
    }
    if (best > 10) continue;
    const double r = best + noise(*rng);
    pts.emplace_back(r * std::cos(a - yaw), r * std::sin(a - yaw));
  }
  return pts;
}

void Print(const char* name, std::vector<double> us) {
  std::sort(us.begin(), us.end());
  std::printf("%-46s n=%5zu  p50 %9.2f us  p99 %9.2f us  max %9.2f us\n", name, us.size(),
              us[us.size() / 2], us[std::min(us.size() - 1, us.size() * 99 / 100)], us.back());
}

double Median(std::vector<double> us) {
  std::sort(us.begin(), us.end());
  return us[us.size() / 2];
}

double Us(Clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
}

// The robot EKF over a synthetic 100 Hz IMU stream with 5 Hz GNSS, 20 Hz speed and 7 Hz ICP, all
// in order; then the same with GNSS 1 s and 10 s late (each late fix re-applies 100 / 1000 IMU
// samples and the updates between).
void BenchRobotEkf(int runs) {
  for (const double gnss_delay_s : {0.0, 1.0, 10.0}) {
    RobotEkf::Options o;
    o.origin_lat_deg = 47.0;
    o.origin_lon_deg = 8.0;
    auto made = RobotEkf::Create(o);
    if (!made.ok()) return;
    RobotEkf& ekf = **made;
    RobotEkf::Vector6 x0 = RobotEkf::Vector6::Zero();
    x0(3) = 1.0;
    (void)ekf.Reset(0, x0, RobotEkf::Matrix6::Identity() * 0.01);
    std::vector<double> imu_us, mag_us, gnss_us, speed_us, rel_us;
    std::vector<GnssSample> pending;
    const int steps = std::max(2000, runs * 40);
    for (int k = 1; k <= steps; ++k) {
      const int64_t t = int64_t{k} * 10000;
      const double ts = static_cast<double>(t) * 1e-6;
      ImuSample imu;
      imu.t_us = t;
      imu.gyro_z_radps = 0.1 * std::sin(0.3 * ts);
      if (gnss_delay_s == 0.0 && k % 10 == 0) {
        // A magnetometer reading that passes its checks: the field seen at the filter's yaw.
        const double a = M_PI / 2 - ekf.Latest().yaw_rad;
        imu.has_mag = true;
        imu.mag_x_ut = 48.0 * std::cos(1.13) * std::cos(a);
        imu.mag_y_ut = 48.0 * std::cos(1.13) * std::sin(a);
        imu.mag_z_ut = -48.0 * std::sin(1.13);
      }
      auto t0 = Clock::now();
      ekf.AddImu(imu);
      (imu.has_mag ? mag_us : imu_us).push_back(Us(t0));
      if (k % 5 == 1) {
        SpeedSample sp;
        sp.t_us = t - 500;
        sp.speed_mps = 1.0;
        t0 = Clock::now();
        ekf.AddSpeed(sp);
        speed_us.push_back(Us(t0));
      }
      if (k % 14 == 0) {
        RelativePoseSample r;
        r.t0_us = t - 140000;
        r.t1_us = t;
        r.dx_m = 0.14;
        r.covariance = Eigen::Vector3d(1e-4, 1e-4, 1e-5).asDiagonal();
        t0 = Clock::now();
        ekf.AddRelativePose(r);
        rel_us.push_back(Us(t0));
      }
      if (k % 20 == 3) {
        const Eigen::Vector2d p =
            ekf.Estimate(t - 2000).valid
                ? Eigen::Vector2d(ekf.Estimate(t - 2000).x_m, ekf.Estimate(t - 2000).y_m)
                : Eigen::Vector2d::Zero();
        GnssSample g;
        g.t_us = t - 2000;
        g.lat_deg = 47.0 + p.y() / 111195.0;
        g.lon_deg = 8.0 + p.x() / (111195.0 * std::cos(47.0 * M_PI / 180.0));
        g.fix_quality = 1;
        g.satellites = 9;
        g.hdop = 1.0;
        pending.push_back(g);
      }
      while (!pending.empty() &&
             pending.front().t_us + static_cast<int64_t>(gnss_delay_s * 1e6) <= t) {
        t0 = Clock::now();
        ekf.AddGnss(pending.front());
        gnss_us.push_back(Us(t0));
        pending.erase(pending.begin());
      }
    }
    char name[96];
    if (gnss_delay_s == 0.0) {
      Print("robot ekf imu predict (AddImu)", imu_us);
      Print("robot ekf imu predict + magnetometer update", mag_us);
      Print("robot ekf speed update (0.5 ms late)", speed_us);
      Print("robot ekf relative pose (icp) update", rel_us);
      Print("robot ekf gnss update (2 ms late)", gnss_us);
    } else {
      std::snprintf(name, sizeof(name), "robot ekf gnss %.0f s late (re-propagate)", gnss_delay_s);
      Print(name, gnss_us);
      std::snprintf(name, sizeof(name), "robot ekf imu predict with gnss %.0f s late",
                    gnss_delay_s);
      Print(name, imu_us);
    }
  }
}

// Lidar odometry per scan: 7 Hz scans of a moving robot, 140 ms revolution with per-point times.
void BenchLidarOdometry(int runs, std::mt19937_64* rng) {
  for (const int n : {360, 720}) {
    auto made = LidarOdometry::Create(LidarOdometry::Options{});
    if (!made.ok()) return;
    LidarOdometry& lo = **made;
    std::vector<double> us;
    int invalid = 0;
    for (int i = 0; i < runs; ++i) {
      const double x = 0.07 * (i % 20);
      LidarScan scan;
      scan.t_us = int64_t{i + 1} * 142857;
      for (const Eigen::Vector2d& p : RoomScan(n, x - 2.0, 0.0, 0.0, rng)) {
        scan.points.push_back({p.x(), p.y(), scan.t_us - 70000});
      }
      if (i % 20 == 0) lo.Restart();
      const auto t0 = Clock::now();
      const LidarOdometryResult r = lo.Process(scan, MotionPrior{true, 0.5, 0.0});
      if (i % 20 == 0) continue;  // The keyscan-only call.
      us.push_back(Us(t0));
      invalid += r.valid ? 0 : 1;
    }
    char name[64];
    std::snprintf(name, sizeof(name), "lidar odometry %d-point scans (%d invalid)", n, invalid);
    Print(name, us);
  }
}

// Map matching: a 720-beam, 10 m scan at a corner between two buildings, the prior 3.4 m and
// 0.03 rad off (the GNSS bias it exists to remove), against the two outlines.
void BenchMapMatcher(int runs, std::mt19937_64* rng) {
  const std::vector<std::vector<Eigen::Vector2d>> rings = {
      {{2, 2}, {20, 2}, {20, 15}, {2, 15}}, {{-15, -12}, {-3, -12}, {-3, 1}, {-15, 1}}};
  std::vector<autopilot::bench::Segment> walls;
  for (const auto& r : rings) {
    for (std::size_t i = 0; i < r.size(); ++i) {
      const Eigen::Vector2d a = r[i], b = r[(i + 1) % r.size()];
      walls.push_back({a.x(), a.y(), b.x(), b.y()});
    }
  }
  std::normal_distribution<double> noise(0.0, 0.01);
  const double tx = 0.5, ty = -1.0, tyaw = 0.3;
  std::vector<Eigen::Vector2d> scan;
  for (int i = 0; i < 720; ++i) {
    const double a = -M_PI + i * 2.0 * M_PI / 720;
    double r = std::numeric_limits<double>::infinity();
    for (const auto& w : walls)
      r = std::min(
          r, autopilot::bench::RayToSegmentM(tx, ty, std::cos(tyaw + a), std::sin(tyaw + a), w));
    if (r > 10.0) continue;
    r += noise(*rng);
    scan.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  // The defaults against thin walls without the seen-through check (the matcher before session
  // 7), and the defaults with a prior whose 4 m std widens the window to 12 m (the start beside
  // a building), interleaved so that all see the same machine load.
  MapMatcher::Options thin;
  thin.solid_buildings = false;
  thin.max_seen_through_fraction = 1.0;
  auto checked = MapMatcher::Create(rings, MapMatcher::Options{});
  auto plain = MapMatcher::Create(rings, thin);
  if (!checked.ok() || !plain.ok()) return;
  constexpr int kVariants = 3;
  const double prior_std_m[kVariants] = {0.0, 0.0, 4.0};
  std::vector<double> us[kVariants];
  int invalid[kVariants] = {0, 0, 0};
  double worst_m[kVariants] = {0.0, 0.0, 0.0};
  for (int i = 0; i < runs; ++i) {
    for (int k = 0; k < kVariants; ++k) {
      const auto t0 = Clock::now();
      const MapMatch m =
          (k == 1 ? *plain : *checked)
              .Match(scan, {tx + 3.0, ty - 1.6, tyaw + 0.03}, nullptr, prior_std_m[k]);
      us[k].push_back(Us(t0));
      invalid[k] += m.valid ? 0 : 1;
      worst_m[k] = std::max(worst_m[k], std::hypot(m.pose.x_m - tx, m.pose.y_m - ty));
    }
  }
  const char* const what[kVariants] = {"", " (thin walls, unchecked)",
                                       " (prior std 4 m: 12 m window)"};
  for (int k = 0; k < kVariants; ++k) {
    char name[120];
    std::snprintf(name, sizeof(name),
                  "map match%s, %zu points, prior 3.4 m off (%d invalid, err %.2f m)", what[k],
                  scan.size(), invalid[k], worst_m[k]);
    Print(name, us[k]);
  }
  std::printf("map match 12 m window / 6 m: %.2fx (p50)\n", Median(us[2]) / Median(us[0]));
}

// Scan-to-map odometry against scan-to-scan ICP on the same drive: `runs` scans of n beams
// along the room and back at 5 cm and up to 1.7 deg a scan, each scan timed after the map's
// first second.
void BenchScanToMap(int runs, std::mt19937_64* rng) {
  auto s2s = IcpMatcher::Create(IcpMatcher::Options{});
  if (!s2s.ok()) return;
  for (const int n : {360, 720}) {
    auto odo = ScanToMapOdometry::Create(ScanToMapOdometry::Options{});
    if (!odo.ok()) return;
    std::vector<double> map_us, s2s_us;
    int invalid = 0;
    double worst_m = 0.0;
    Pose2d truth{-3.0, 0.0, 0.0};
    std::vector<Eigen::Vector2d> previous;
    for (int i = 0; i < runs + 10; ++i) {
      const Pose2d before = truth;
      const double dir = (i / 120) % 2 == 0 ? 1.0 : -1.0;
      truth.x_m += dir * 0.05;
      truth.yaw_rad = 0.3 * std::sin(0.1 * i);
      const auto scan = RoomScan(n, truth.x_m, truth.y_m, truth.yaw_rad, rng);
      const Pose2d prior = Between(before, truth);
      auto t0 = Clock::now();
      const ScanToMapOdometry::Result r = (*odo)->Add(scan, 0.1 * i, prior, truth);
      const double map_dt = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
      if (i >= 10) {
        map_us.push_back(map_dt);
        invalid += r.valid ? 0 : 1;
        worst_m = std::max(worst_m, std::hypot(r.pose.x_m - truth.x_m, r.pose.y_m - truth.y_m));
        t0 = Clock::now();
        const IcpResult m = s2s->Match(previous, scan, prior);
        s2s_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
        (void)m;
      }
      previous = scan;
    }
    char name[120];
    std::snprintf(name, sizeof(name), "scan-to-map %d-point scans (%d invalid, err %.3f m)", n,
                  invalid, worst_m);
    Print(name, map_us);
    std::snprintf(name, sizeof(name), "scan-to-scan icp %d-point scans, same drive", n);
    Print(name, s2s_us);
    std::printf("scan-to-map / scan-to-scan %d points: %.2fx (p50)\n", n,
                Median(map_us) / Median(s2s_us));
  }
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::max(10, std::atoi(argv[1])) : 200;
  std::mt19937_64 rng(1);
  auto matcher = IcpMatcher::Create(IcpMatcher::Options{});
  if (!matcher.ok()) {
    std::fprintf(stderr, "estimation_bench: %s\n", matcher.status().ToString().c_str());
    return 1;
  }
  std::printf("estimation_bench: %d runs each\n", runs);
  for (const int n : {360, 720}) {
    std::vector<double> us;
    int invalid = 0;
    for (int i = 0; i < runs; ++i) {
      const auto ref = RoomScan(n, 0, 0, 0, &rng);
      const auto cur = RoomScan(n, 0.05, -0.02, 0.03, &rng);  // one scan period of motion
      const auto t0 = Clock::now();
      const IcpResult r = matcher->Match(ref, cur, Pose2d{});
      us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      invalid += r.valid ? 0 : 1;
    }
    char name[64];
    std::snprintf(name, sizeof(name), "icp %d-point scans (%d invalid)", n, invalid);
    Print(name, us);
  }
  LandmarkEkf::Options o;
  std::vector<LandmarkXy> landmarks = {{6, 0}, {-6, 0}, {0, 6},  {0, -6},
                                       {4, 4}, {-4, 4}, {4, -4}, {-4, -4}};
  LandmarkEkf ekf(o, landmarks, LandmarkEkf::State::Zero(),
                  LandmarkEkf::Covariance::Identity() * 1e-4);
  std::vector<double> predict_us;
  std::vector<double> update_us;
  for (int i = 0; i < runs * 50; ++i) {
    auto t0 = Clock::now();
    ekf.Predict(1.0, 0.1, 0.01);
    predict_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    const auto& s = ekf.state();
    const auto z =
        LandmarkEkf::Measure(s, landmarks[static_cast<std::size_t>(i % 8)], o.lidar_offset_m);
    t0 = Clock::now();
    ekf.UpdateRangeBearing(i % 8, z(0), z(1));
    update_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  Print("landmark ekf predict", predict_us);
  Print("landmark ekf range/bearing update", update_us);
  BenchLidarOdometry(runs, &rng);
  BenchScanToMap(runs, &rng);
  BenchMapMatcher(runs, &rng);
  BenchRobotEkf(runs);
  return 0;
}
