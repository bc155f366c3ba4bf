#include "autopilot/estimation/scan_to_map.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <unordered_map>
#include <utility>

namespace autopilot::estimation {
namespace {

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

struct MapPoint {
  Eigen::Vector2d p;
  Eigen::Vector2d n;  // Unit normal; zero when the point has no line-like neighbourhood.
};

struct Voxel {
  std::vector<MapPoint> points;
  double first_t_s = 0.0;
  double last_t_s = 0.0;
};

using VoxelKey = std::uint64_t;

VoxelKey Key(std::int32_t ix, std::int32_t iy) {
  return (static_cast<VoxelKey>(static_cast<std::uint32_t>(ix)) << 32) |
         static_cast<std::uint32_t>(iy);
}

// The state of one Gauss-Newton registration at its last linearisation.
struct Registration {
  Pose2d pose;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();  // Sum of w J^T J.
  double weighted_sq = 0.0;                     // Sum of w r^2.
  double weight_sum = 0.0;
  int rows = 0;
  int matched = 0;
  Eigen::Matrix2d line_info = Eigen::Matrix2d::Zero();  // Sum of n n^T over line matches.
  int lines = 0;
  int iterations = 0;
  double cost = 0.0;  // Geman-McClure cost, an unmatched point costing 1.
  std::vector<double> point_cost;  // Each scan point's cost; negative: no correspondence.
};

// A point of the scan being registered, with its normal in the sensor frame.
struct ScanPoint {
  Eigen::Vector2d p;
  Eigen::Vector2d n;
};

}  // namespace

core::Status ScanToMapOdometry::Options::Validate() const {
  auto bad = [](const char* name, double v, const char* range) {
    return core::InvalidArgumentError(std::string(name) + " must be in " + range + ", got " +
                                      std::to_string(v));
  };
  if (!InRange(voxel_size_m, 0.02, 5.0)) return bad("voxel_size_m", voxel_size_m, "[0.02, 5]");
  if (max_points_per_voxel < 1 || max_points_per_voxel > 100) {
    return bad("max_points_per_voxel", max_points_per_voxel, "[1, 100]");
  }
  if (!InRange(min_point_spacing_m, 0.0, 1.0)) {
    return bad("min_point_spacing_m", min_point_spacing_m, "[0, 1]");
  }
  if (search_reach_voxels < 1 || search_reach_voxels > 5) {
    return bad("search_reach_voxels", search_reach_voxels, "[1, 5]");
  }
  if (!InRange(max_slide_m, 1e-9, 10.0)) return bad("max_slide_m", max_slide_m, "(0, 10]");
  if (!InRange(map_radius_m, 1.0, 1000.0)) return bad("map_radius_m", map_radius_m, "[1, 1000]");
  if (!InRange(initial_threshold_m, 1e-9, 10.0)) {
    return bad("initial_threshold_m", initial_threshold_m, "(0, 10]");
  }
  if (!InRange(min_sigma_m, 1e-9, 1.0)) return bad("min_sigma_m", min_sigma_m, "(0, 1]");
  if (!InRange(min_motion_m, 0.0, 10.0)) return bad("min_motion_m", min_motion_m, "[0, 10]");
  if (max_iterations < 1 || max_iterations > 500) {
    return bad("max_iterations", max_iterations, "[1, 500]");
  }
  if (candidate_iterations < 1 || candidate_iterations > 100) {
    return bad("candidate_iterations", candidate_iterations, "[1, 100]");
  }
  if (!InRange(convergence_m, 1e-12, 1.0)) return bad("convergence_m", convergence_m, "(0, 1]");
  if (!InRange(convergence_rad, 1e-12, 1.0)) {
    return bad("convergence_rad", convergence_rad, "(0, 1]");
  }
  if (normal_half_window < 1 || normal_half_window > 20) {
    return bad("normal_half_window", normal_half_window, "[1, 20]");
  }
  if (!InRange(normal_radius_m, 1e-9, 5.0)) {
    return bad("normal_radius_m", normal_radius_m, "(0, 5]");
  }
  if (!InRange(normal_max_flatness, 1e-9, 1.0)) {
    return bad("normal_max_flatness", normal_max_flatness, "(0, 1]");
  }
  if (!InRange(static_min_span_s, 0.0, 60.0)) {
    return bad("static_min_span_s", static_min_span_s, "[0, 60]");
  }
  if (min_confirmed_voxels < 0 || min_confirmed_voxels > 1000000) {
    return bad("min_confirmed_voxels", min_confirmed_voxels, "[0, 1e6]");
  }
  if (min_points < 3 || min_points > 100000) return bad("min_points", min_points, "[3, 100000]");
  if (min_correspondences < 3 || min_correspondences > 100000) {
    return bad("min_correspondences", min_correspondences, "[3, 100000]");
  }
  if (!(degenerate_eigen_ratio >= 0.0 && degenerate_eigen_ratio <= 0.5)) {
    return bad("degenerate_eigen_ratio", degenerate_eigen_ratio, "[0, 0.5]");
  }
  return core::Status::Ok();
}

struct ScanToMapOdometry::Impl {
  explicit Impl(const Options& o) : options(o), inv_voxel(1.0 / o.voxel_size_m) {}

  Options options;
  double inv_voxel;
  std::unordered_map<VoxelKey, Voxel> voxels;
  int confirmed = 0;  // Confirmed voxels after the last update.
  int scans = 0;
  Pose2d last_pose;
  double last_t_s = 0.0;
  Pose2d last_increment;  // Previous scan -> last scan, for the constant-velocity hypothesis.
  double last_dt_s = 0.0;
  bool matching = false;  // The first second is over: scans add their points to the map.
  double start_t_s = 0.0;  // Time of the scan that started the map.
  double correction_sse = 0.0;  // Sum of squared prediction corrections (as displacements).
  int corrections = 0;

  std::int32_t Cell(double v) const { return static_cast<std::int32_t>(std::floor(v * inv_voxel)); }

  bool Confirmed(const Voxel& v) const {
    return v.last_t_s - v.first_t_s >= options.static_min_span_s;
  }

  double Sigma() const {
    if (corrections == 0) return options.initial_threshold_m;
    return std::max(options.min_sigma_m, std::sqrt(correction_sse / corrections));
  }

  // Finite points with a normal each from their beam-order neighbours.
  std::vector<ScanPoint> Prepare(const std::vector<Eigen::Vector2d>& raw) const {
    std::vector<Eigen::Vector2d> pts;
    pts.reserve(raw.size());
    for (const Eigen::Vector2d& p : raw) {
      if (p.allFinite()) pts.push_back(p);
    }
    std::vector<ScanPoint> out(pts.size());
    const int n = static_cast<int>(pts.size());
    const double r2 = options.normal_radius_m * options.normal_radius_m;
    for (int i = 0; i < n; ++i) {
      out[static_cast<size_t>(i)].p = pts[static_cast<size_t>(i)];
      out[static_cast<size_t>(i)].n = Eigen::Vector2d::Zero();
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      int m = 0;
      const int lo = std::max(0, i - options.normal_half_window);
      const int hi = std::min(n - 1, i + options.normal_half_window);
      for (int j = lo; j <= hi; ++j) {
        if ((pts[static_cast<size_t>(j)] - pts[static_cast<size_t>(i)]).squaredNorm() > r2) {
          continue;
        }
        mean += pts[static_cast<size_t>(j)];
        ++m;
      }
      if (m < 3) continue;
      mean /= m;
      Eigen::Matrix2d c = Eigen::Matrix2d::Zero();
      for (int j = lo; j <= hi; ++j) {
        const Eigen::Vector2d d = pts[static_cast<size_t>(j)] - mean;
        if ((pts[static_cast<size_t>(j)] - pts[static_cast<size_t>(i)]).squaredNorm() > r2) {
          continue;
        }
        c += d * d.transpose();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(c);
      if (es.eigenvalues()(0) > options.normal_max_flatness * es.eigenvalues()(1)) continue;
      out[static_cast<size_t>(i)].n = es.eigenvectors().col(0);
    }
    return out;
  }

  // The map point nearest to `q` within `max_dist_m`, among the matching voxels.
  const MapPoint* Nearest(const Eigen::Vector2d& q, double max_dist_m, bool all_voxels) const {
    const int reach = std::clamp(static_cast<int>(std::ceil(max_dist_m * inv_voxel - 0.5)), 1,
                                 options.search_reach_voxels);
    const std::int32_t cx = Cell(q.x()), cy = Cell(q.y());
    double best_d2 = max_dist_m * max_dist_m;
    const MapPoint* best = nullptr;
    for (int dx = -reach; dx <= reach; ++dx) {
      for (int dy = -reach; dy <= reach; ++dy) {
        const auto it = voxels.find(Key(cx + dx, cy + dy));
        if (it == voxels.end()) continue;
        if (!all_voxels && !Confirmed(it->second)) continue;
        for (const MapPoint& mp : it->second.points) {
          const double d2 = (mp.p - q).squaredNorm();
          if (d2 < best_d2) {
            best_d2 = d2;
            best = &mp;
          }
        }
      }
    }
    return best;
  }

  Registration Register(const std::vector<ScanPoint>& scan, const Pose2d& start, double tau,
                        double kappa2, bool all_voxels, int max_iterations) const {
    Registration r;
    double yaw = start.yaw_rad;
    Eigen::Vector2d t(start.x_m, start.y_m);
    // Graduated kernel: the first iterations weigh with a scale as wide as the threshold,
    // halving down to the final one, so a start off by more than the final scale still moves
    // (Geman-McClure flattens beyond its scale, and Gauss-Newton would stop where it started).
    double scale2 = std::max(kappa2, 0.25 * tau * tau);
    for (int iter = 0; iter < max_iterations; ++iter) {
      const double c = std::cos(yaw), s = std::sin(yaw);
      const double k2 = scale2;
      scale2 = std::max(kappa2, 0.25 * scale2);
      r = Registration{};
      r.pose = {t.x(), t.y(), yaw};
      r.iterations = iter + 1;
      Eigen::Vector3d g = Eigen::Vector3d::Zero();
      double cost = 0.0;
      r.point_cost.assign(scan.size(), -1.0);
      for (size_t i = 0; i < scan.size(); ++i) {
        const ScanPoint& sp = scan[i];
        const Eigen::Vector2d arm(c * sp.p.x() - s * sp.p.y(), s * sp.p.x() + c * sp.p.y());
        const Eigen::Vector2d w = t + arm;
        const MapPoint* q = Nearest(w, tau, all_voxels);
        if (q == nullptr) {
          cost += 1.0;
          continue;
        }
        ++r.matched;
        const Eigen::Vector2d e = w - q->p;
        const Eigen::Vector2d perp(-arm.y(), arm.x());  // d(arm)/d(yaw).
        auto add_row = [&](const Eigen::Vector2d& dir, double share) {
          const double res = dir.dot(e);
          const Eigen::Vector3d j(dir.x(), dir.y(), dir.dot(perp));
          const double k = k2 / (k2 + res * res);
          const double wgt = k * k;
          r.h += wgt * j * j.transpose();
          g += wgt * res * j;
          r.weighted_sq += wgt * res * res;
          r.weight_sum += wgt;
          cost += share * (1.0 - k);
          r.point_cost[i] = std::max(r.point_cost[i], 0.0) + share * (1.0 - k);
          ++r.rows;
        };
        // A point slid along the map's line past `max_slide_m` lies beyond where the map has
        // seen that line (its edge, as a start lagging behind the robot puts the newest points):
        // a free match there would pull every start back onto the old view.
        if (q->n.squaredNorm() > 0.5 && (e - q->n * q->n.dot(e)).norm() > options.max_slide_m) {
          --r.matched;
          cost += 1.0;
          continue;
        }
        if (q->n.squaredNorm() > 0.5) {
          add_row(q->n, 1.0);
          r.line_info += q->n * q->n.transpose();
          ++r.lines;
        } else {
          add_row(Eigen::Vector2d::UnitX(), 0.5);
          add_row(Eigen::Vector2d::UnitY(), 0.5);
        }
      }
      r.cost = cost;
      if (r.matched < options.min_correspondences) break;
      const Eigen::Vector3d dx = r.h.ldlt().solve(-g);
      if (!dx.allFinite()) break;
      t += dx.head<2>();
      yaw = WrapAngle(yaw + dx.z());
      if (k2 <= kappa2 && dx.head<2>().norm() < options.convergence_m &&
          std::abs(dx.z()) < options.convergence_rad) {
        break;
      }
    }
    // The statistics belong to the last linearisation; the pose is the final update's.
    r.pose = {t.x(), t.y(), yaw};
    return r;
  }

  // Adds the scan at `pose`; `touch_only` only marks the voxels it hits as seen again.
  void Insert(const std::vector<ScanPoint>& scan, const Pose2d& pose, double t_s,
              bool touch_only = false) {
    const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
    const double spacing2 = options.min_point_spacing_m * options.min_point_spacing_m;
    const size_t cap = static_cast<size_t>(options.max_points_per_voxel);
    for (const ScanPoint& sp : scan) {
      const Eigen::Vector2d w(pose.x_m + c * sp.p.x() - s * sp.p.y(),
                              pose.y_m + s * sp.p.x() + c * sp.p.y());
      const Eigen::Vector2d n(c * sp.n.x() - s * sp.n.y(), s * sp.n.x() + c * sp.n.y());
      const VoxelKey key = Key(Cell(w.x()), Cell(w.y()));
      if (touch_only) {
        const auto seen = voxels.find(key);
        if (seen != voxels.end()) seen->second.last_t_s = std::max(seen->second.last_t_s, t_s);
        continue;
      }
      auto [it, fresh] = voxels.try_emplace(key);
      Voxel& v = it->second;
      if (fresh) {
        v.first_t_s = t_s;
        v.points.reserve(cap);
      }
      v.last_t_s = std::max(v.last_t_s, t_s);
      if (v.points.size() >= cap) continue;
      bool close = false;
      for (const MapPoint& mp : v.points) {
        if ((mp.p - w).squaredNorm() < spacing2) {
          close = true;
          break;
        }
      }
      if (!close) v.points.push_back({w, n});
    }
    const double r2 = options.map_radius_m * options.map_radius_m;
    confirmed = 0;
    for (auto it = voxels.begin(); it != voxels.end();) {
      const Eigen::Vector2d centre = it->second.points.empty() ? Eigen::Vector2d(pose.x_m, pose.y_m)
                                                                : it->second.points.front().p;
      if ((centre - Eigen::Vector2d(pose.x_m, pose.y_m)).squaredNorm() > r2) {
        it = voxels.erase(it);
        continue;
      }
      if (Confirmed(it->second)) ++confirmed;
      ++it;
    }
  }
};

core::StatusOr<std::unique_ptr<ScanToMapOdometry>> ScanToMapOdometry::Create(
    const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return std::unique_ptr<ScanToMapOdometry>(
      new ScanToMapOdometry(std::make_unique<Impl>(options)));
}

ScanToMapOdometry::ScanToMapOdometry(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ScanToMapOdometry::~ScanToMapOdometry() = default;
const ScanToMapOdometry::Options& ScanToMapOdometry::options() const { return impl_->options; }
int ScanToMapOdometry::scans() const { return impl_->scans; }

void ScanToMapOdometry::Reset() {
  const Options o = impl_->options;
  impl_ = std::make_unique<Impl>(o);
}

ScanToMapOdometry::Result ScanToMapOdometry::Add(const std::vector<Eigen::Vector2d>& points,
                                                 double t_s, const Pose2d& prediction,
                                                 const Pose2d& start) {
  Impl& m = *impl_;
  const Options& o = m.options;
  Result result;
  const std::vector<ScanPoint> scan = m.Prepare(points);
  const bool finite_prediction = std::isfinite(prediction.x_m) && std::isfinite(prediction.y_m) &&
                                 std::isfinite(prediction.yaw_rad);
  if (m.scans == 0) {
    result.pose = start;
    if (static_cast<int>(scan.size()) < o.min_points) {
      result.reason = "too few points to start the map: " + std::to_string(scan.size());
      return result;
    }
    ++m.scans;
    m.last_pose = start;
    m.last_t_s = t_s;
    m.start_t_s = t_s;
    m.Insert(scan, start, t_s);
    result.valid = true;
    result.map_voxels = static_cast<int>(m.voxels.size());
    result.confirmed_voxels = m.confirmed;
    return result;
  }
  const Pose2d predicted =
      finite_prediction ? Compose(m.last_pose, prediction) : m.last_pose;
  result.pose = predicted;
  ++m.scans;
  auto keep_prediction = [&](std::string reason) {
    result.reason = std::move(reason);
    m.last_pose = predicted;
    m.last_t_s = t_s;
    result.map_voxels = static_cast<int>(m.voxels.size());
    result.confirmed_voxels = m.confirmed;
    return result;
  };
  if (!finite_prediction) return keep_prediction("prediction is not finite");
  if (static_cast<int>(scan.size()) < o.min_points) {
    return keep_prediction("too few points: " + std::to_string(scan.size()));
  }

  // Until the map's first voxels are confirmed, the scans that follow the first one are
  // registered against it alone and only mark its voxels as seen again: a person walking along
  // would otherwise read as still in their own points and become part of the map.
  const bool bootstrap = !m.matching && t_s - m.start_t_s < o.static_min_span_s;
  if (!bootstrap) m.matching = true;
  const double sigma = m.Sigma();
  const double tau = 3.0 * sigma;
  const double kappa2 = (sigma / 3.0) * (sigma / 3.0);
  const bool all_voxels = bootstrap || m.confirmed < o.min_confirmed_voxels;
  result.sigma_m = sigma;

  // Registration from the prediction, and from the constant-velocity and standing-still
  // hypotheses: wheel odometry stalls and jumps now and then (the MIT log's freezes for a second
  // and then catches up by a metre and 30 deg), more than the threshold can absorb. The start
  // with the lowest robust cost after a few iterations is refined.
  std::vector<Pose2d> starts = {predicted};
  if (m.scans > 2 && m.last_dt_s > 0.0) {
    const double f = std::clamp((t_s - m.last_t_s) / m.last_dt_s, 0.0, 3.0);
    starts.push_back(Compose(m.last_pose, {m.last_increment.x_m * f, m.last_increment.y_m * f,
                                           m.last_increment.yaw_rad * f}));
  }
  starts.push_back(m.last_pose);
  std::vector<Registration> tried;
  for (const Pose2d& from : starts) {
    tried.push_back(m.Register(scan, from, tau, kappa2, all_voxels, o.candidate_iterations));
  }
  size_t pick = 0;
  for (size_t k = 1; k < tried.size(); ++k) {
    if (tried[k].cost < tried[pick].cost) pick = k;
  }
  Registration best = tried[pick];
  const Pose2d chosen = best.pose;
  best = m.Register(scan, chosen, tau, kappa2, all_voxels, o.max_iterations);
  // A scan that finds confirmed voxels for fewer than half its points looks mostly at new
  // ground (a corner turned, a door passed), not at moving things, which are few: it is
  // matched against every voxel as well and keeps the match that explains more of it.
  if (!all_voxels && best.matched < static_cast<int>(scan.size()) / 2) {
    Registration wide = m.Register(scan, chosen, tau, kappa2, true, o.max_iterations);
    if (wide.matched > best.matched) best = wide;
  }
  result.iterations = best.iterations;
  const int matched = best.matched;
  result.correspondences = matched;
  result.overlap = static_cast<double>(matched) / static_cast<double>(scan.size());
  if (matched < o.min_correspondences) {
    return keep_prediction("too few correspondences: " + std::to_string(matched) + " of " +
                           std::to_string(scan.size()));
  }
  Pose2d estimate = best.pose;
  if (!std::isfinite(estimate.x_m) || !std::isfinite(estimate.y_m) ||
      !std::isfinite(estimate.yaw_rad)) {
    return keep_prediction("registration diverged");
  }
  const double var_r = best.weight_sum > 0.0 && best.rows > 3
                           ? best.weighted_sq / best.weight_sum * static_cast<double>(best.rows) /
                                 static_cast<double>(best.rows - 3)
                           : o.min_sigma_m * o.min_sigma_m;
  const Eigen::Matrix3d hw = best.h / std::max(best.weight_sum / std::max(best.rows, 1), 1e-12);
  result.covariance = var_r * hw.inverse();
  if (!result.covariance.allFinite()) result.covariance = Eigen::Matrix3d::Identity();
  if (best.lines >= 10) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(best.line_info / best.lines);
    result.min_eigen_ratio = std::max(0.0, es.eigenvalues()(0));
    const Eigen::Vector2d wd = es.eigenvectors().col(0);
    const double c = std::cos(estimate.yaw_rad), s = std::sin(estimate.yaw_rad);
    result.weak_direction = Eigen::Vector2d(c * wd.x() + s * wd.y(), -s * wd.x() + c * wd.y());
    if (result.min_eigen_ratio < o.degenerate_eigen_ratio) {
      const double along = wd.dot(Eigen::Vector2d(predicted.x_m - estimate.x_m,
                                                  predicted.y_m - estimate.y_m));
      estimate.x_m += along * wd.x();
      estimate.y_m += along * wd.y();
      result.degenerate = true;
    }
  }

  // The correction to the prediction, as the RMS displacement it causes at the scan's points.
  // (Measured from the start the registration was refined from instead, sigma shrinks below
  // the prediction's real errors and MIT CSAIL's drift grows tenfold.)
  const Pose2d correction = Between(predicted, estimate);
  if (std::hypot(prediction.x_m, prediction.y_m) >= o.min_motion_m) {
    const double cc = std::cos(correction.yaw_rad), cs = std::sin(correction.yaw_rad);
    double sq = 0.0;
    for (const ScanPoint& sp : scan) {
      const Eigen::Vector2d moved(correction.x_m + cc * sp.p.x() - cs * sp.p.y(),
                                  correction.y_m + cs * sp.p.x() + cc * sp.p.y());
      sq += (moved - sp.p).squaredNorm();
    }
    m.correction_sse += sq / static_cast<double>(scan.size());
    ++m.corrections;
  }
  m.Insert(scan, estimate, t_s, /*touch_only=*/bootstrap);
  m.last_increment = Between(m.last_pose, estimate);
  m.last_dt_s = t_s - m.last_t_s;
  m.last_pose = estimate;
  m.last_t_s = t_s;
  result.valid = true;
  result.pose = estimate;
  result.map_voxels = static_cast<int>(m.voxels.size());
  result.confirmed_voxels = m.confirmed;
  return result;
}

}  // namespace autopilot::estimation
