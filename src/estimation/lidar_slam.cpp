#include "autopilot/estimation/lidar_slam.hpp"

#include <ceres/ceres.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

namespace autopilot::estimation {
namespace {

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

// Residual of a relative-pose edge a -> b against its measurement z, in sigmas.
struct EdgeCost {
  Pose2d z;
  Eigen::Vector3d inv_sigma;

  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    const T c = ceres::cos(a[2]);
    const T s = ceres::sin(a[2]);
    const T dx = b[0] - a[0];
    const T dy = b[1] - a[1];
    const T ex = c * dx + s * dy - T(z.x_m);
    const T ey = -s * dx + c * dy - T(z.y_m);
    const T d = b[2] - a[2] - T(z.yaw_rad);
    const T eth = ceres::atan2(ceres::sin(d), ceres::cos(d));
    r[0] = ex * T(inv_sigma.x());
    r[1] = ey * T(inv_sigma.y());
    r[2] = eth * T(inv_sigma.z());
    return true;
  }
};

struct Keyframe {
  double t_s = 0.0;
  Pose2d odometry;                       // The odometry's pose at this keyframe.
  std::array<double, 3> pose{};          // Optimised pose (x, y, yaw).
  std::vector<Eigen::Vector2d> points;   // Sensor frame.
};

struct Edge {
  int from = 0;
  int to = 0;
  Pose2d z;
  Eigen::Vector3d inv_sigma;
  bool loop = false;
};

struct ScanRecord {
  Pose2d odometry;
  int keyframe = 0;
};

Pose2d AsPose(const std::array<double, 3>& p) { return {p[0], p[1], p[2]}; }

}  // namespace

core::Status LidarSlam::Options::Validate() const {
  AUTOPILOT_RETURN_IF_ERROR(odometry.Validate());
  auto bad = [](const char* name, double v, const char* range) {
    return core::InvalidArgumentError(std::string(name) + " must be in " + range + ", got " +
                                      std::to_string(v));
  };
  if (!InRange(keyframe_distance_m, 1e-9, 100.0)) {
    return bad("keyframe_distance_m", keyframe_distance_m, "(0, 100]");
  }
  if (!InRange(keyframe_angle_rad, 1e-9, std::numbers::pi)) {
    return bad("keyframe_angle_rad", keyframe_angle_rad, "(0, pi]");
  }
  if (!InRange(loop_search_radius_m, 1e-9, 1000.0)) {
    return bad("loop_search_radius_m", loop_search_radius_m, "(0, 1000]");
  }
  if (!InRange(loop_min_age_s, 0.0, 1e6)) return bad("loop_min_age_s", loop_min_age_s, "[0, 1e6]");
  if (submap_half_keyframes < 0 || submap_half_keyframes > 100) {
    return bad("submap_half_keyframes", submap_half_keyframes, "[0, 100]");
  }
  if (!InRange(loop_min_goodness, 0.0, 1.0)) {
    return bad("loop_min_goodness", loop_min_goodness, "[0, 1]");
  }
  for (const auto& [name, v] : {std::pair{"loop_max_stddev_m", loop_max_stddev_m},
                                std::pair{"odometry_stddev_m", odometry_stddev_m},
                                std::pair{"loop_stddev_m", loop_stddev_m},
                                std::pair{"loop_stddev_rad", loop_stddev_rad}}) {
    if (!InRange(v, 1e-9, 10.0)) return bad(name, v, "(0, 10]");
  }
  if (!InRange(odometry_stddev_per_m, 0.0, 10.0)) {
    return bad("odometry_stddev_per_m", odometry_stddev_per_m, "[0, 10]");
  }
  return core::Status::Ok();
}

struct LidarSlam::Impl {
  Impl(const Options& o, std::unique_ptr<ScanToMapOdometry> odo, IcpMatcher m)
      : options(o), odometry(std::move(odo)), matcher(std::move(m)) {}

  Options options;
  std::unique_ptr<ScanToMapOdometry> odometry;
  IcpMatcher matcher;
  std::vector<Keyframe> keyframes;
  std::vector<Edge> edges;
  std::vector<ScanRecord> scans;
  Stats stats;

  Eigen::Vector3d OdometryInvSigma(const Pose2d& z) const {
    const double d = std::hypot(z.x_m, z.y_m);
    const double st = options.odometry_stddev_m + options.odometry_stddev_per_m * d;
    const double sr = options.odometry_stddev_m + options.odometry_stddev_per_m *
                                                      std::abs(z.yaw_rad);
    return {1.0 / st, 1.0 / st, 1.0 / sr};
  }

  void Optimise() {
    if (keyframes.size() < 2) return;
    ceres::Problem problem;
    for (const Edge& e : edges) {
      auto* cost =
          new ceres::AutoDiffCostFunction<EdgeCost, 3, 3, 3>(new EdgeCost{e.z, e.inv_sigma});
      problem.AddResidualBlock(cost, e.loop ? new ceres::CauchyLoss(1.0) : nullptr,
                               keyframes[static_cast<size_t>(e.from)].pose.data(),
                               keyframes[static_cast<size_t>(e.to)].pose.data());
    }
    problem.SetParameterBlockConstant(keyframes.front().pose.data());
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    so.max_num_iterations = 50;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    for (Keyframe& k : keyframes) k.pose[2] = WrapAngle(k.pose[2]);
    ++stats.optimisations;
  }

  // Tries to close a loop from the newest keyframe to an older one near it.
  void SearchLoop() {
    const int n = static_cast<int>(keyframes.size()) - 1;
    const Keyframe& cur = keyframes.back();
    int best = -1;
    double best_d = options.loop_search_radius_m;
    for (int m = 0; m < n; ++m) {
      const Keyframe& k = keyframes[static_cast<size_t>(m)];
      if (cur.t_s - k.t_s < options.loop_min_age_s) continue;
      const double d = std::hypot(k.pose[0] - cur.pose[0], k.pose[1] - cur.pose[1]);
      if (d <= best_d) {
        best_d = d;
        best = m;
      }
    }
    if (best < 0) return;
    const Keyframe& ref = keyframes[static_cast<size_t>(best)];
    const Pose2d ref_pose = AsPose(ref.pose);
    std::vector<Eigen::Vector2d> submap;
    const int lo = std::max(0, best - options.submap_half_keyframes);
    const int hi = std::min(n - 1, best + options.submap_half_keyframes);
    for (int m = lo; m <= hi; ++m) {
      const Keyframe& k = keyframes[static_cast<size_t>(m)];
      if (cur.t_s - k.t_s < options.loop_min_age_s) continue;
      const Pose2d rel = Between(ref_pose, AsPose(k.pose));
      const double c = std::cos(rel.yaw_rad), s = std::sin(rel.yaw_rad);
      for (const Eigen::Vector2d& p : k.points) {
        submap.emplace_back(rel.x_m + c * p.x() - s * p.y(), rel.y_m + s * p.x() + c * p.y());
      }
    }
    ++stats.loop_candidates;
    const IcpResult match = matcher.Match(submap, cur.points, Between(ref_pose, AsPose(cur.pose)));
    if (!match.valid || match.goodness < options.loop_min_goodness) return;
    const double sd = std::sqrt(std::max(0.0, match.covariance(0, 0) + match.covariance(1, 1)));
    if (!(sd <= options.loop_max_stddev_m)) return;
    edges.push_back({best, n, match.reference_from_current,
                     {1.0 / options.loop_stddev_m, 1.0 / options.loop_stddev_m,
                      1.0 / options.loop_stddev_rad},
                     true});
    ++stats.loop_closures;
    Optimise();
  }

  Pose2d PoseOf(const ScanRecord& s) const {
    const Keyframe& k = keyframes[static_cast<size_t>(s.keyframe)];
    return Compose(AsPose(k.pose), Between(k.odometry, s.odometry));
  }
};

core::StatusOr<std::unique_ptr<LidarSlam>> LidarSlam::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  auto odometry = ScanToMapOdometry::Create(options.odometry);
  if (!odometry.ok()) return odometry.status();
  IcpMatcher::Options icp;
  icp.max_correspondence_distance_m = 1.5;
  icp.max_iterations = 100;
  icp.min_goodness = 0.0;  // The closure test applies its own.
  auto matcher = IcpMatcher::Create(icp);
  if (!matcher.ok()) return matcher.status();
  return std::unique_ptr<LidarSlam>(new LidarSlam(
      std::make_unique<Impl>(options, std::move(odometry).value(), std::move(matcher).value())));
}

LidarSlam::LidarSlam(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LidarSlam::~LidarSlam() = default;

LidarSlam::Stats LidarSlam::stats() const {
  Stats s = impl_->stats;
  s.scans = static_cast<int>(impl_->scans.size());
  s.keyframes = static_cast<int>(impl_->keyframes.size());
  return s;
}

Pose2d LidarSlam::Add(const std::vector<Eigen::Vector2d>& points, double t_s,
                      const Pose2d& prediction, const Pose2d& start) {
  Impl& m = *impl_;
  const ScanToMapOdometry::Result r = m.odometry->Add(points, t_s, prediction, start);
  bool key = m.keyframes.empty();
  if (!key) {
    const Pose2d since = Between(m.keyframes.back().odometry, r.pose);
    key = std::hypot(since.x_m, since.y_m) >= m.options.keyframe_distance_m ||
          std::abs(since.yaw_rad) >= m.options.keyframe_angle_rad;
  }
  if (key) {
    Keyframe k;
    k.t_s = t_s;
    k.odometry = r.pose;
    if (m.keyframes.empty()) {
      k.pose = {r.pose.x_m, r.pose.y_m, r.pose.yaw_rad};
    } else {
      const Keyframe& last = m.keyframes.back();
      const Pose2d z = Between(last.odometry, r.pose);
      const Pose2d p = Compose(AsPose(last.pose), z);
      k.pose = {p.x_m, p.y_m, p.yaw_rad};
      const int from = static_cast<int>(m.keyframes.size()) - 1;
      m.edges.push_back({from, from + 1, z, m.OdometryInvSigma(z), false});
    }
    for (const Eigen::Vector2d& p : points) {
      if (p.allFinite()) k.points.push_back(p);
    }
    m.keyframes.push_back(std::move(k));
    m.SearchLoop();
  }
  m.scans.push_back({r.pose, static_cast<int>(m.keyframes.size()) - 1});
  return m.PoseOf(m.scans.back());
}

std::vector<Pose2d> LidarSlam::Finish() {
  Impl& m = *impl_;
  m.Optimise();
  std::vector<Pose2d> poses;
  poses.reserve(m.scans.size());
  for (const ScanRecord& s : m.scans) poses.push_back(m.PoseOf(s));
  return poses;
}

}  // namespace autopilot::estimation
