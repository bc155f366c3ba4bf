// ICP time per scan for 360- and 720-point scans (MRPT CICP through IcpMatcher) and the landmark
// EKF's predict and update cost. Prints p50/p99/max; not a test: usage `estimation_bench [runs]`.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "autopilot/estimation/icp_matcher.hpp"
#include "autopilot/estimation/landmark_ekf.hpp"

namespace {

using namespace autopilot::estimation;
using Clock = std::chrono::steady_clock;

// A lidar in a 10 x 7 m room with two boxes: `n` beams over 360 deg from `pose`.
std::vector<Eigen::Vector2d> RoomScan(int n, double x, double y, double yaw, std::mt19937_64* rng) {
  struct Seg {
    double ax, ay, bx, by;
  };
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
      const double ex = s.bx - s.ax;
      const double ey = s.by - s.ay;
      const double den = dx * ey - dy * ex;
      if (std::abs(den) < 1e-12) continue;
      const double t = ((s.ax - x) * ey - (s.ay - y) * ex) / den;
      const double u = ((s.ax - x) * dy - (s.ay - y) * dx) / den;
      if (t > 0 && u >= 0 && u <= 1) best = std::min(best, t);
    }
    if (best > 10) continue;
    const double r = best + noise(*rng);
    pts.emplace_back(r * std::cos(a - yaw), r * std::sin(a - yaw));
  }
  return pts;
}

void Print(const char* name, std::vector<double> us) {
  std::sort(us.begin(), us.end());
  std::printf("%-36s n=%5zu  p50 %9.2f us  p99 %9.2f us  max %9.2f us\n", name, us.size(),
              us[us.size() / 2], us[std::min(us.size() - 1, us.size() * 99 / 100)], us.back());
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
  return 0;
}
