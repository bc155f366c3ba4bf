#include "autopilot/estimation/log_map.hpp"

#include <Eigen/Geometry>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <ostream>
#include <vector>

#include "autopilot/config/channels.hpp"
#include "autopilot/estimation/lidar_odometry.hpp"
#include "autopilot/estimation/lidar_slam.hpp"
#include "autopilot/mapping/occupancy_grid.hpp"
#include "autopilot/pose_estimate_t.hpp"
#include "autopilot/scan_t.hpp"

namespace autopilot::estimation {
namespace {

struct Estimate {
  std::int64_t t_us = 0;
  Pose2d pose;
  Pose2d odom;  // base_link in the odom frame: continuous, no GNSS or map corrections
  double speed_mps = 0.0;
  double yaw_rate_radps = 0.0;
  double position_std_m = 1.0;
  double yaw_std_rad = 1.0;
};

// Where the estimate put one revolution, and how sure it was.
struct Anchor {
  Pose2d slam;      // the SLAM's pose
  Pose2d estimate;  // the estimate's
  double position_weight = 0.0;  // 1 / variance
  double yaw_weight = 0.0;
};

// The rigid motion that lays the SLAM's poses on the estimate's: the rotation is the weighted
// circular mean of their headings' differences (the filter's heading, magnetometer and walls,
// pins it better than positions on a small loop do), the translation then the weighted mean of
// the positions' differences.
Pose2d RigidFit(const std::vector<Anchor>& anchors) {
  double sin_sum = 0.0, cos_sum = 0.0;
  for (const Anchor& a : anchors) {
    const double d = a.estimate.yaw_rad - a.slam.yaw_rad;
    sin_sum += a.yaw_weight * std::sin(d);
    cos_sum += a.yaw_weight * std::cos(d);
  }
  const double yaw = sin_sum == 0.0 && cos_sum == 0.0 ? 0.0 : std::atan2(sin_sum, cos_sum);
  const Eigen::Rotation2Dd rot(yaw);
  double w_sum = 0.0;
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
  for (const Anchor& a : anchors) {
    const Eigen::Vector2d moved = rot * Eigen::Vector2d(a.slam.x_m, a.slam.y_m);
    t += a.position_weight * (Eigen::Vector2d(a.estimate.x_m, a.estimate.y_m) - moved);
    w_sum += a.position_weight;
  }
  if (w_sum > 0.0) t /= w_sum;
  return {t.x(), t.y(), yaw};
}

struct Revolution {
  LidarScan scan;  // Sample times in the log's clock.
};

}  // namespace

int BuildLogMap(const std::string& log_path, const std::string& out_dir, std::ostream& out,
                const LogMapOptions& options) {
  lcm::LogFile log(log_path, "r");
  if (!log.good()) {
    out << "error: cannot open LCM log " << log_path << "\n";
    return 1;
  }
  std::vector<Estimate> estimates;
  std::vector<Revolution> revolutions;
  int undecodable = 0, incomplete = 0;
  while (const lcm::LogEvent* e = log.readNextEvent()) {
    if (e->channel == config::kPoseEstimate) {
      autopilot::pose_estimate_t m;
      if (m.decode(e->data, 0, e->datalen) < 0) {
        ++undecodable;
        continue;
      }
      if (!m.converged) continue;
      estimates.push_back({m.header.sample_time_us, {m.x_m, m.y_m, m.yaw_rad},
                           {m.odom_x_m, m.odom_y_m, m.odom_yaw_rad}, m.speed_mps,
                           m.yaw_rate_radps, m.position_std_m, m.yaw_std_rad});
    } else if (e->channel == config::kScan) {
      autopilot::scan_t m;
      if (m.decode(e->data, 0, e->datalen) < 0) {
        ++undecodable;
        continue;
      }
      if (!m.complete || m.num_samples < 2) {
        ++incomplete;
        continue;
      }
      Revolution r;
      r.scan.points.reserve(static_cast<size_t>(m.num_samples));
      std::int64_t last_us = m.header.sample_time_us;
      for (int i = 0; i < m.num_samples; ++i) {
        const auto k = static_cast<size_t>(i);
        const double range = m.range_m[k];
        const std::int64_t t = m.header.sample_time_us + m.time_offset_us[k];
        last_us = std::max(last_us, t);
        if (!(range > 0.0) || range > options.max_range_m) continue;
        const double a = m.angle_rad[k];
        // SCAN ranges are from the lidar's centre, lidar_x_m ahead of base_link.
        r.scan.points.push_back({options.lidar_x_m + range * std::cos(a), range * std::sin(a), t});
      }
      r.scan.t_us = last_us;
      revolutions.push_back(std::move(r));
    }
  }
  std::sort(estimates.begin(), estimates.end(),
            [](const Estimate& a, const Estimate& b) { return a.t_us < b.t_us; });
  out << "log: " << revolutions.size() << " revolutions (" << incomplete << " incomplete), "
      << estimates.size() << " converged estimates, " << undecodable << " undecodable\n";
  if (revolutions.empty() || estimates.empty()) {
    out << "error: the log needs SCAN and converged POSE_ESTIMATE messages\n";
    return 1;
  }
  auto latest = [&](std::int64_t t_us) -> const Estimate* {
    auto it = std::upper_bound(estimates.begin(), estimates.end(), t_us,
                               [](std::int64_t t, const Estimate& e) { return t < e.t_us; });
    if (it == estimates.begin()) return nullptr;
    return &*(it - 1);
  };
  LidarSlam::Options so;
  so.odometry.map_radius_m = options.max_range_m;
  auto slam = LidarSlam::Create(so);
  if (!slam.ok()) {
    out << "error: " << slam.status().ToString() << "\n";
    return 1;
  }
  const auto start = std::chrono::steady_clock::now();
  std::vector<Eigen::Vector3d> grid_poses;
  std::vector<std::vector<Eigen::Vector2d>> grid_scans;
  std::vector<double> times_s;
  std::vector<Anchor> anchors;  // the map's anchor: one per revolution
  bool have_previous = false;
  Pose2d previous_end;
  int skipped = 0;
  for (const Revolution& r : revolutions) {
    const Estimate* e = latest(r.scan.t_us);
    // Before the estimate converged, or so long after the last one that its motion says nothing.
    if (e == nullptr || r.scan.t_us - e->t_us > 500'000) {
      ++skipped;
      continue;
    }
    // The estimate at the revolution's end, moved along its speed and yaw rate.
    const double lead_s = static_cast<double>(r.scan.t_us - e->t_us) * 1e-6;
    const Pose2d lead = LidarOdometry::Arc(e->speed_mps, e->yaw_rate_radps, lead_s);
    const Pose2d at_end = Compose(e->pose, lead);
    const Pose2d odom_at_end = Compose(e->odom, lead);
    std::vector<Eigen::Vector2d> points =
        LidarOdometry::Deskew(r.scan, MotionPrior{true, e->speed_mps, e->yaw_rate_radps});
    // The motion since the previous revolution from the odom frame: the map frame's estimate
    // jumps where a fix or a wall match corrects it, and the SLAM takes the prediction's word
    // along a lone wall.
    const Pose2d prediction = have_previous ? Between(previous_end, odom_at_end) : Pose2d{};
    const double t_s = static_cast<double>(r.scan.t_us) * 1e-6;
    (*slam)->Add(points, t_s, prediction, at_end);
    previous_end = odom_at_end;
    have_previous = true;
    grid_scans.push_back(std::move(points));
    times_s.push_back(t_s);
    const auto weight = [](double sd, double floor) {
      sd = std::max(sd, floor);
      return std::isfinite(sd) ? 1.0 / (sd * sd) : 0.0;
    };
    anchors.push_back({{}, at_end, weight(e->position_std_m, options.min_anchor_std_m),
                       weight(e->yaw_std_rad, options.min_anchor_yaw_std_rad)});
  }
  if (grid_scans.empty()) {
    out << "error: no revolution after the estimate converged\n";
    return 1;
  }
  const std::vector<Pose2d> poses = (*slam)->Finish();
  // The SLAM's frame starts at the first converged estimate, which may be the GNSS's alone;
  // laid rigidly on the whole drive's estimates, each weighted by the inverse of its variance,
  // the map sits where the estimate was surest (beside the walls it matched), and stretches of
  // GNSS-only drift count little.
  if (poses.size() != anchors.size()) {
    out << "error: the SLAM returned " << poses.size() << " poses for " << anchors.size()
        << " revolutions\n";
    return 1;
  }
  for (std::size_t i = 0; i < poses.size(); ++i) anchors[i].slam = poses[i];
  const Pose2d anchor = RigidFit(anchors);
  double moved_m = 0.0;
  for (const Pose2d& p : poses) {
    const Pose2d q = Compose(anchor, p);
    moved_m = std::max(moved_m, std::hypot(q.x_m - p.x_m, q.y_m - p.y_m));
    grid_poses.emplace_back(q.x_m, q.y_m, q.yaw_rad);
  }
  mapping::OccupancyGrid::Options go;
  go.resolution_m = options.resolution_m;
  go.max_range_m = options.max_range_m;
  auto grid = mapping::WriteMapFolder(out_dir, times_s, grid_poses, grid_scans, go);
  if (!grid.ok()) {
    out << "error: " << grid.status().ToString() << "\n";
    return 1;
  }
  char line[256];
  const LidarSlam::Stats st = (*slam)->stats();
  const double whole_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::snprintf(line, sizeof line,
                "map: %zu revolutions (%d before the estimate converged), %d keyframes, %d loop "
                "closures, %dx%d cells of %.3f m, %.2f s\n",
                grid_scans.size(), skipped, st.keyframes, st.loop_closures, grid->width(),
                grid->height(), grid->resolution_m(), whole_s);
  out << line;
  std::snprintf(line, sizeof line,
                "anchor: laid on the estimate (inverse-variance weights), moved by up to %.3f m "
                "and %.4f rad\n",
                moved_m, anchor.yaw_rad);
  out << line;
  out << "wrote " << out_dir << "/map.pgm, map.yaml, trajectory.txt\n";
  return 0;
}

}  // namespace autopilot::estimation
