#include "autopilot/estimation/lidar_odometry.hpp"

#include <mrpt/maps/CSimplePointsMap.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <numbers>
#include <optional>
#include <utility>

namespace autopilot::estimation {
namespace {

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

Pose2d Inverse(const Pose2d& a) {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  return {-c * a.x_m - s * a.y_m, s * a.x_m - c * a.y_m, WrapAngle(-a.yaw_rad)};
}

Eigen::Vector2d Apply(const Pose2d& a, const Eigen::Vector2d& p) {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  return {a.x_m + c * p.x() - s * p.y(), a.y_m + s * p.x() + c * p.y()};
}

LidarOdometryResult Invalid(std::string reason) {
  LidarOdometryResult r;
  r.valid = false;
  r.reason = std::move(reason);
  return r;
}

// The checks every match passes, with `pose` the matched pose (its translation in the frame of
// `weak`, a unit vector) and `guess` the prior's. Degenerate geometry: the match is refused
// (reject_degenerate), or along the weak direction, where ICP slides freely, the prior's
// translation is taken and said not to be known. Otherwise a match ICP itself is unsure of is
// refused. Returns the refusal, or nothing with `pose` and `cov` adjusted.
std::optional<LidarOdometryResult> CheckMatch(const LidarOdometry::Options& o, double ratio,
                                              const Eigen::Vector2d& weak, const Pose2d& guess,
                                              double worst_var_m2, Pose2d& pose,
                                              Eigen::Matrix3d& cov, bool& degenerate) {
  if (ratio < o.degenerate_eigen_ratio) {
    if (o.reject_degenerate) {
      LidarOdometryResult bad =
          Invalid("degenerate geometry (min eigen ratio " + std::to_string(ratio) + ")");
      bad.degenerate = true;
      bad.min_eigen_ratio = ratio;
      return bad;
    }
    degenerate = true;
    const Eigen::Vector2d t(pose.x_m, pose.y_m);
    const Eigen::Vector2d tg(guess.x_m, guess.y_m);
    const Eigen::Vector2d tn = t + weak * weak.dot(tg - t);
    pose.x_m = tn.x();
    pose.y_m = tn.y();
    cov.topLeftCorner<2, 2>() +=
        o.degenerate_stddev_m * o.degenerate_stddev_m * weak * weak.transpose();
    return std::nullopt;
  }
  if (worst_var_m2 > o.max_stddev_m * o.max_stddev_m) {
    char why[96];
    std::snprintf(why, sizeof(why), "too uncertain (translation std %.2f m > %.2f m)",
                  std::sqrt(worst_var_m2), o.max_stddev_m);
    LidarOdometryResult bad = Invalid(why);
    bad.min_eigen_ratio = ratio;
    return bad;
  }
  return std::nullopt;
}

}  // namespace

core::Status LidarOdometry::Options::Validate() const {
  AUTOPILOT_RETURN_IF_ERROR(icp.Validate());
  AUTOPILOT_RETURN_IF_ERROR(scan_to_map.Validate());
  auto bad = [](const std::string& name, double v, const char* range) {
    return core::InvalidArgumentError(name + " must be in " + range + ", got " + std::to_string(v));
  };
  if (!InRange(keyscan_distance_m, 1e-9, 10.0)) {
    return bad("keyscan_distance_m", keyscan_distance_m, "(0, 10]");
  }
  if (!InRange(keyscan_angle_rad, 1e-9, std::numbers::pi)) {
    return bad("keyscan_angle_rad", keyscan_angle_rad, "(0, pi]");
  }
  if (!InRange(keyscan_min_overlap, 0.0, 1.0)) {
    return bad("keyscan_min_overlap", keyscan_min_overlap, "[0, 1]");
  }
  if (!InRange(degenerate_eigen_ratio, 0.0, 1.0)) {
    return bad("degenerate_eigen_ratio", degenerate_eigen_ratio, "[0, 1]");
  }
  if (!InRange(degenerate_stddev_m, 1e-9, 100.0)) {
    return bad("degenerate_stddev_m", degenerate_stddev_m, "(0, 100]");
  }
  if (normal_neighbours < 3 || normal_neighbours > 50) {
    return bad("normal_neighbours", normal_neighbours, "[3, 50]");
  }
  if (!InRange(normal_max_distance_m, 1e-9, 5.0)) {
    return bad("normal_max_distance_m", normal_max_distance_m, "(0, 5]");
  }
  if (!InRange(min_stddev_m, 1e-9, 10.0)) return bad("min_stddev_m", min_stddev_m, "(0, 10]");
  if (!InRange(max_stddev_m, 1e-9, 100.0)) return bad("max_stddev_m", max_stddev_m, "(0, 100]");
  if (!InRange(min_stddev_rad, 1e-9, 10.0)) {
    return bad("min_stddev_rad", min_stddev_rad, "(0, 10]");
  }
  if (!InRange(min_range_m, 0.0, 100.0)) return bad("min_range_m", min_range_m, "[0, 100]");
  if (!InRange(max_range_m, min_range_m, 1000.0)) {
    return bad("max_range_m", max_range_m, "[min_range_m, 1000]");
  }
  if (!InRange(max_gap_s, 1e-9, 10.0)) return bad("max_gap_s", max_gap_s, "(0, 10]");
  return core::Status::Ok();
}

struct LidarOdometry::Impl {
  Impl(const Options& o, IcpMatcher m) : options(o), matcher(std::move(m)) {}

  Options options;
  IcpMatcher matcher;
  std::unique_ptr<ScanToMapOdometry> map_odometry;  // Matcher::kScanToMap.
  bool map_started = false;
  Pose2d map_prev_pose;  // Its pose at the previous scan.
  bool has_key = false;
  std::vector<Eigen::Vector2d> key_points;
  std::vector<std::optional<Eigen::Vector2d>> key_normals;
  mrpt::maps::CSimplePointsMap key_map;  // Its k-d tree is built once per keyscan.
  Pose2d key_from_prev;
  int64_t prev_t_us = 0;

  void SetKey(std::vector<Eigen::Vector2d> points, int64_t t_us) {
    key_points = std::move(points);
    key_map.clear();
    key_map.reserve(key_points.size());
    for (const Eigen::Vector2d& p : key_points) {
      key_map.insertPoint(static_cast<float>(p.x()), static_cast<float>(p.y()));
    }
    key_normals.assign(key_points.size(), std::nullopt);
    std::vector<size_t> idx;
    std::vector<float> d2;
    const float max_d2 =
        static_cast<float>(options.normal_max_distance_m * options.normal_max_distance_m);
    for (size_t i = 0; i < key_points.size() && key_points.size() >= 3; ++i) {
      key_map.kdTreeNClosestPoint2DIdx(static_cast<float>(key_points[i].x()),
                                       static_cast<float>(key_points[i].y()),
                                       static_cast<size_t>(options.normal_neighbours), idx, d2);
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      int n = 0;
      for (size_t k = 0; k < idx.size(); ++k) {
        if (d2[k] > max_d2) continue;
        mean += key_points[idx[k]];
        ++n;
      }
      if (n < 3) continue;
      mean /= n;
      Eigen::Matrix2d c = Eigen::Matrix2d::Zero();
      for (size_t k = 0; k < idx.size(); ++k) {
        if (d2[k] > max_d2) continue;
        const Eigen::Vector2d d = key_points[idx[k]] - mean;
        c += d * d.transpose();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(c);
      // A line-like neighbourhood only: a blob has no normal.
      if (es.eigenvalues()(0) > 0.1 * es.eigenvalues()(1)) continue;
      key_normals[i] = es.eigenvectors().col(0);
    }
    key_from_prev = Pose2d{};
    prev_t_us = t_us;
    has_key = true;
  }

  // Translational point-to-line information per matched point and its weakest direction.
  void Degeneracy(const std::vector<Eigen::Vector2d>& points, const Pose2d& key_from_cur,
                  double max_dist_m, double& ratio, Eigen::Vector2d& weak) {
    Eigen::Matrix2d h = Eigen::Matrix2d::Zero();
    int m = 0;
    const float max_d2 = static_cast<float>(max_dist_m * max_dist_m);
    for (const Eigen::Vector2d& p : points) {
      const Eigen::Vector2d q = Apply(key_from_cur, p);
      float d2 = 0.0f;
      const size_t i =
          key_map.kdTreeClosestPoint2D(static_cast<float>(q.x()), static_cast<float>(q.y()), d2);
      if (d2 > max_d2 || i >= key_normals.size() || !key_normals[i]) continue;
      const Eigen::Vector2d& n = *key_normals[i];
      h += n * n.transpose();
      ++m;
    }
    ratio = 0.0;
    weak = Eigen::Vector2d::UnitX();
    if (m < 10) return;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(h / m);
    ratio = std::max(0.0, es.eigenvalues()(0));
    weak = es.eigenvectors().col(0);
  }
};

core::StatusOr<std::unique_ptr<LidarOdometry>> LidarOdometry::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  auto matcher = IcpMatcher::Create(options.icp);
  if (!matcher.ok()) return matcher.status();
  auto impl = std::make_unique<Impl>(options, std::move(matcher).value());
  if (options.matcher == Matcher::kScanToMap) {
    auto map_odometry = ScanToMapOdometry::Create(options.scan_to_map);
    if (!map_odometry.ok()) return map_odometry.status();
    impl->map_odometry = std::move(map_odometry).value();
  }
  return std::unique_ptr<LidarOdometry>(new LidarOdometry(std::move(impl)));
}

LidarOdometry::LidarOdometry(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LidarOdometry::~LidarOdometry() = default;
const LidarOdometry::Options& LidarOdometry::options() const { return impl_->options; }
void LidarOdometry::Restart() {
  impl_->has_key = false;
  impl_->map_started = false;
  if (impl_->map_odometry) impl_->map_odometry->Reset();
}

Pose2d LidarOdometry::Arc(double v, double r, double dt) {
  const double a = r * dt;
  double s = 1.0, c = a / 2.0;
  if (std::abs(a) > 1e-6) {
    s = std::sin(a) / a;
    c = (1.0 - std::cos(a)) / a;
  }
  return {v * dt * s, v * dt * c, a};
}

LidarScan LidarOdometry::FromRevolution(const std::vector<double>& angle_rad,
                                        const std::vector<double>& range_m, int64_t start_us,
                                        int64_t end_us) {
  LidarScan scan;
  scan.t_us = end_us;
  const size_t n = std::min(angle_rad.size(), range_m.size());
  scan.points.reserve(n);
  const double span_us = static_cast<double>(end_us - start_us);
  for (size_t i = 0; i < n; ++i) {
    const double r = range_m[i], a = angle_rad[i];
    if (!std::isfinite(r) || !std::isfinite(a) || !(r > 0.0)) continue;
    const double f = n > 1 ? static_cast<double>(i) / static_cast<double>(n - 1) : 1.0;
    scan.points.push_back({r * std::cos(a), r * std::sin(a),
                           start_us + static_cast<int64_t>(std::llround(f * span_us))});
  }
  return scan;
}

std::vector<Eigen::Vector2d> LidarOdometry::Deskew(const LidarScan& scan,
                                                   const MotionPrior& prior) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(scan.points.size());
  for (const ScanPoint& p : scan.points) {
    const Eigen::Vector2d q(p.x_m, p.y_m);
    if (!prior.valid) {
      out.push_back(q);
      continue;
    }
    // Pose of base_link at the point's time in base_link at the reference time (dt <= 0).
    const double dt = static_cast<double>(p.t_us - scan.t_us) * 1e-6;
    out.push_back(Apply(Arc(prior.speed_mps, prior.yaw_rate_radps, dt), q));
  }
  return out;
}

LidarOdometryResult LidarOdometry::Process(const LidarScan& scan, const MotionPrior& prior_in) {
  Impl& m = *impl_;
  const Options& o = m.options;
  MotionPrior prior = prior_in;
  if (prior.valid && (!std::isfinite(prior.speed_mps) || !std::isfinite(prior.yaw_rate_radps))) {
    prior.valid = false;
  }
  LidarScan clean;
  clean.t_us = scan.t_us;
  clean.points.reserve(scan.points.size());
  for (const ScanPoint& p : scan.points) {
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m)) continue;
    const double r = std::hypot(p.x_m, p.y_m);
    if (r < o.min_range_m || r > o.max_range_m) continue;
    // A point time far from the revolution is a driver bug: deskew it as taken at t_us.
    ScanPoint q = p;
    if (std::abs(static_cast<double>(p.t_us - scan.t_us)) > 1e6) q.t_us = scan.t_us;
    clean.points.push_back(q);
  }
  if (clean.points.empty()) return Invalid("empty scan");
  std::vector<Eigen::Vector2d> points = Deskew(clean, prior);

  if (m.map_odometry) return ProcessAgainstMap(std::move(points), scan.t_us, prior);
  try {
    if (m.has_key) {
      const double gap_s = static_cast<double>(scan.t_us - m.prev_t_us) * 1e-6;
      if (!(gap_s > 0.0)) {
        return Invalid("scan not newer than the previous one");
      }
      if (gap_s > o.max_gap_s) m.has_key = false;
    }
    if (!m.has_key) {
      m.SetKey(std::move(points), scan.t_us);
      LidarOdometryResult r = Invalid("keyscan set (first scan or restart)");
      r.new_keyscan = true;
      return r;
    }
    const int64_t t0 = m.prev_t_us;
    const double dt = static_cast<double>(scan.t_us - t0) * 1e-6;
    const Pose2d motion = prior.valid ? Arc(prior.speed_mps, prior.yaw_rate_radps, dt) : Pose2d{};
    const Pose2d guess = Compose(m.key_from_prev, motion);
    const IcpResult icp = m.matcher.Match(m.key_points, points, guess);
    if (!icp.valid) {
      LidarOdometryResult r = Invalid("ICP: " + icp.reason);
      m.SetKey(std::move(points), scan.t_us);
      r.new_keyscan = true;
      return r;
    }
    LidarOdometryResult r;
    r.overlap = icp.goodness;
    r.icp_iterations = icp.iterations;
    Pose2d key_from_cur = icp.reference_from_current;
    Eigen::Matrix3d cov = icp.covariance;
    const double worst_var_m2 =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov.topLeftCorner<2, 2>())
            .eigenvalues()
            .maxCoeff();
    cov(0, 0) += o.min_stddev_m * o.min_stddev_m;
    cov(1, 1) += o.min_stddev_m * o.min_stddev_m;
    cov(2, 2) += o.min_stddev_rad * o.min_stddev_rad;

    Eigen::Vector2d weak_key;
    m.Degeneracy(points, key_from_cur, std::max(3.0 * o.icp.min_correspondence_distance_m, 0.1),
                 r.min_eigen_ratio, weak_key);
    if (auto bad = CheckMatch(o, r.min_eigen_ratio, weak_key, guess, worst_var_m2, key_from_cur,
                              cov, r.degenerate)) {
      // Dead-reckon through it: the keyscan stays, the prior carries the pose.
      m.key_from_prev = guess;
      m.prev_t_us = scan.t_us;
      return *bad;
    }
    // Increment prev -> current, covariance rotated into prev's frame (the error the two matches
    // share through the keyscan is neglected).
    const Pose2d inc = Compose(Inverse(m.key_from_prev), key_from_cur);
    Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
    const double c = std::cos(m.key_from_prev.yaw_rad), s = std::sin(m.key_from_prev.yaw_rad);
    a.topLeftCorner<2, 2>() << c, s, -s, c;
    const Eigen::Matrix3d cov_inc = a * cov * a.transpose();
    const double ck = std::cos(key_from_cur.yaw_rad), sk = std::sin(key_from_cur.yaw_rad);
    r.weak_direction = Eigen::Vector2d(ck * weak_key.x() + sk * weak_key.y(),
                                       -sk * weak_key.x() + ck * weak_key.y());
    r.increment.t0_us = t0;
    r.increment.t1_us = scan.t_us;
    r.increment.dx_m = inc.x_m;
    r.increment.dy_m = inc.y_m;
    r.increment.dyaw_rad = inc.yaw_rad;
    r.increment.covariance = 0.5 * (cov_inc + cov_inc.transpose());
    r.valid = true;

    const bool far = std::hypot(key_from_cur.x_m, key_from_cur.y_m) > o.keyscan_distance_m ||
                     std::abs(key_from_cur.yaw_rad) > o.keyscan_angle_rad ||
                     icp.goodness < o.keyscan_min_overlap;
    if (far) {
      m.SetKey(std::move(points), scan.t_us);
      r.new_keyscan = true;
    } else {
      m.key_from_prev = key_from_cur;
      m.prev_t_us = scan.t_us;
    }
    return r;
  } catch (const std::exception& e) {
    m.has_key = false;
    return Invalid(std::string("lidar odometry failed: ") + e.what());
  }
}

LidarOdometryResult LidarOdometry::StartMap(const std::vector<Eigen::Vector2d>& points,
                                            int64_t t_us) {
  Impl& m = *impl_;
  const ScanToMapOdometry::Result first =
      m.map_odometry->Add(points, static_cast<double>(t_us) * 1e-6, {}, {});
  if (!first.valid) return Invalid("local map not started: " + first.reason);
  m.map_started = true;
  m.map_prev_pose = first.pose;
  m.prev_t_us = t_us;
  LidarOdometryResult r = Invalid("local map started (first scan or restart)");
  r.new_keyscan = true;
  return r;
}

LidarOdometryResult LidarOdometry::ProcessAgainstMap(std::vector<Eigen::Vector2d> points,
                                                     int64_t t_us, const MotionPrior& prior) {
  Impl& m = *impl_;
  const Options& o = m.options;
  if (m.map_started) {
    const double gap_s = static_cast<double>(t_us - m.prev_t_us) * 1e-6;
    if (!(gap_s > 0.0)) return Invalid("scan not newer than the previous one");
    if (gap_s > o.max_gap_s) {
      m.map_started = false;
      m.map_odometry->Reset();
    }
  }
  const double t_s = static_cast<double>(t_us) * 1e-6;
  if (!m.map_started) return StartMap(points, t_us);
  const int64_t t0 = m.prev_t_us;
  const double dt = static_cast<double>(t_us - t0) * 1e-6;
  const Pose2d motion = prior.valid ? Arc(prior.speed_mps, prior.yaw_rate_radps, dt) : Pose2d{};
  const ScanToMapOdometry::Result reg = m.map_odometry->Add(points, t_s, motion);
  const Pose2d prev = m.map_prev_pose;
  m.map_prev_pose = reg.pose;
  m.prev_t_us = t_us;
  if (!reg.valid) {
    // The local map no longer explains the scan (driven out of its reach across open ground, a
    // new view round a corner): a failed match adds nothing to the map, so it would fail for
    // ever. As the keyscan after a failed ICP, the map starts again from this scan.
    m.map_started = false;
    m.map_odometry->Reset();
    LidarOdometryResult r = Invalid("scan to map: " + reg.reason);
    if (StartMap(points, t_us).new_keyscan) r.new_keyscan = true;
    return r;
  }


  LidarOdometryResult r;
  r.overlap = reg.overlap;
  r.icp_iterations = reg.iterations;
  r.min_eigen_ratio = reg.min_eigen_ratio;
  // The registration's covariance is of the new pose in the map's axes; the previous pose was
  // registered against the same map, so it stands for the increment's too.
  Eigen::Matrix3d cov = reg.covariance;
  const double worst_var_m2 =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov.topLeftCorner<2, 2>())
          .eigenvalues()
          .maxCoeff();
  // Into the previous pose's frame, with the floor.
  Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
  const double c = std::cos(prev.yaw_rad), s = std::sin(prev.yaw_rad);
  a.topLeftCorner<2, 2>() << c, s, -s, c;
  cov = a * cov * a.transpose();
  cov(0, 0) += o.min_stddev_m * o.min_stddev_m;
  cov(1, 1) += o.min_stddev_m * o.min_stddev_m;
  cov(2, 2) += o.min_stddev_rad * o.min_stddev_rad;
  Pose2d inc = Between(prev, reg.pose);
  // The weak direction in the previous frame: it is reported in the current base_link.
  const double ci = std::cos(inc.yaw_rad), si = std::sin(inc.yaw_rad);
  const Eigen::Vector2d weak_prev(ci * reg.weak_direction.x() - si * reg.weak_direction.y(),
                                  si * reg.weak_direction.x() + ci * reg.weak_direction.y());
  if (auto bad = CheckMatch(o, r.min_eigen_ratio, weak_prev, motion, worst_var_m2, inc, cov,
                            r.degenerate)) {
    return *bad;
  }
  r.weak_direction = reg.weak_direction;
  r.increment.t0_us = t0;
  r.increment.t1_us = t_us;
  r.increment.dx_m = inc.x_m;
  r.increment.dy_m = inc.y_m;
  r.increment.dyaw_rad = inc.yaw_rad;
  r.increment.covariance = 0.5 * (cov + cov.transpose());
  r.valid = true;
  return r;
}

}  // namespace autopilot::estimation
