#include "autopilot/mapping/local_costmap.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>

namespace autopilot::mapping {
namespace {

// OcTreeKey = floor(coord / resolution) + 2^15 (OcTreeBaseImpl::coordToKey).
constexpr int kKeyOffset = 32768;

bool InOpen(double v, double lo, double hi) { return v > lo && v < hi; }
bool InClosed(double v, double lo, double hi) { return v >= lo && v <= hi; }

bool Finite(const SensorPose2d& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.yaw_rad) &&
         std::isfinite(p.z_m);
}

struct ObstaclePoint {
  Eigen::Vector2d map;
  core::TimeUs sample_time_us = 0;
};

}  // namespace

bool Costmap2d::CellOf(double x_m, double y_m, int* col, int* row) const {
  if (!(resolution_m > 0.0) || cells.empty()) return false;
  const double c = std::floor((x_m - origin_x_m) / resolution_m);
  const double r = std::floor((y_m - origin_y_m) / resolution_m);
  if (!(c >= 0.0 && r >= 0.0 && c < width && r < height)) return false;
  *col = static_cast<int>(c);
  *row = static_cast<int>(r);
  return true;
}

std::uint8_t Costmap2d::At(double x_m, double y_m) const {
  int col = 0;
  int row = 0;
  if (!CellOf(x_m, y_m, &col, &row)) return kUnknown;
  return AtCell(col, row);
}

core::Status LocalCostmap::Options::Validate() const {
  auto bad = [](const std::string& what) {
    return core::InvalidArgumentError("mapping::LocalCostmap::Options: " + what);
  };
  if (!InClosed(window_size_m, 1.0, 200.0)) return bad("window_size_m must be in [1, 200]");
  if (!InClosed(resolution_m, 0.01, 1.0)) return bad("resolution_m must be in [0.01, 1]");
  if (!InClosed(recenter_distance_m, 0.0, 0.25 * window_size_m)) {
    return bad("recenter_distance_m must be in [0, window_size_m / 4]");
  }
  if (!(min_range_m >= 0.0)) return bad("min_range_m must be >= 0");
  if (!(max_range_m > min_range_m && max_range_m <= 100.0)) {
    return bad("max_range_m must be in (min_range_m, 100]");
  }
  if (!InClosed(no_return_clear_range_m, 0.0, max_range_m)) {
    return bad("no_return_clear_range_m must be in [0, max_range_m]");
  }
  if (!InOpen(prob_hit, 0.5, 1.0)) return bad("prob_hit must be in (0.5, 1)");
  if (!InOpen(prob_miss, 0.0, 0.5)) return bad("prob_miss must be in (0, 0.5)");
  if (!(clamp_min_prob > 0.0 && clamp_min_prob <= prob_miss)) {
    return bad("clamp_min_prob must be in (0, prob_miss]");
  }
  if (!(clamp_max_prob >= prob_hit && clamp_max_prob < 1.0)) {
    return bad("clamp_max_prob must be in [prob_hit, 1)");
  }
  if (!InOpen(occupied_threshold, 0.0, 1.0)) return bad("occupied_threshold must be in (0, 1)");
  if (!(ir_min_range_m >= 0.0 && ir_min_range_m < ir_max_range_m)) {
    return bad("ir_min_range_m must be in [0, ir_max_range_m)");
  }
  if (!(ir_max_range_m <= 2.0)) return bad("ir_max_range_m must be in (ir_min_range_m, 2]");
  if (!(obstacle_max_age_s > 0.0 && obstacle_max_age_s <= 60.0)) {
    return bad("obstacle_max_age_s must be in (0, 60]");
  }
  if (!(std::isfinite(min_z_m) && std::isfinite(max_z_m) && min_z_m < max_z_m)) {
    return bad("min_z_m must be < max_z_m, both finite");
  }
  if (!(inscribed_radius_m >= 0.0 && inscribed_radius_m <= inflation_radius_m)) {
    return bad("inscribed_radius_m must be in [0, inflation_radius_m]");
  }
  if (!(inflation_radius_m <= 5.0)) return bad("inflation_radius_m must be <= 5");
  if (!InClosed(cost_scaling_per_m, 0.0, 100.0))
    return bad("cost_scaling_per_m must be in [0, 100]");
  return core::Status::Ok();
}

struct LocalCostmap::Impl {
  Impl(const Options& o, int n) : options(o), tree(NewTree(o)), res(o.resolution_m), cells(n) {
    const std::size_t count = static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
    free_epoch.assign(count, 0);
    leaf.assign(count, nullptr);
    hit_epoch.assign(count, 0);
    gx0 = -n / 2;
    gy0 = -n / 2;
  }

  static std::unique_ptr<octomap::OcTree> NewTree(const Options& o) {
    auto t = std::make_unique<octomap::OcTree>(o.resolution_m);
    t->setProbHit(o.prob_hit);
    t->setProbMiss(o.prob_miss);
    t->setClampingThresMin(o.clamp_min_prob);
    t->setClampingThresMax(o.clamp_max_prob);
    t->setOccupancyThres(o.occupied_threshold);
    return t;
  }

  std::size_t Index(int col, int row) const {
    return static_cast<std::size_t>(row) * static_cast<std::size_t>(cells) +
           static_cast<std::size_t>(col);
  }

  // Starts one insertion: a fresh epoch for the per-cell marks.
  void Begin() {
    free_list.clear();
    hit_list.clear();
    if (++epoch == 0) {  // wrapped: forget every old mark
      std::fill(free_epoch.begin(), free_epoch.end(), 0U);
      std::fill(hit_epoch.begin(), hit_epoch.end(), 0U);
      epoch = 1;
    }
  }

  // Marks the cells of the ray (sx, sy) -> (ex, ey) (map m) inside the window: every cell the
  // segment crosses is free, except its last one, which is a hit when `hit`. 2D grid traversal
  // (Amanatides & Woo 1987), stopped at the window's edge.
  void MarkRay(double sx, double sy, double ex, double ey, bool hit) {
    const double u0 = sx / res - gx0;
    const double v0 = sy / res - gy0;
    const double u1 = ex / res - gx0;
    const double v1 = ey / res - gy0;
    int c = static_cast<int>(std::floor(u0));
    int r = static_cast<int>(std::floor(v0));
    if (c < 0 || r < 0 || c >= cells || r >= cells) return;
    const int c_end = static_cast<int>(std::floor(u1));
    const int r_end = static_cast<int>(std::floor(v1));
    const double du = u1 - u0;
    const double dv = v1 - v0;
    const int step_c = du > 0 ? 1 : -1;
    const int step_r = dv > 0 ? 1 : -1;
    constexpr double kInf = std::numeric_limits<double>::infinity();
    const double delta_u = du != 0.0 ? std::abs(1.0 / du) : kInf;
    const double delta_v = dv != 0.0 ? std::abs(1.0 / dv) : kInf;
    double t_u = du > 0 ? (std::floor(u0) + 1.0 - u0) * delta_u
                        : (du < 0 ? (u0 - std::floor(u0)) * delta_u : kInf);
    double t_v = dv > 0 ? (std::floor(v0) + 1.0 - v0) * delta_v
                        : (dv < 0 ? (v0 - std::floor(v0)) * delta_v : kInf);
    int steps = std::abs(c_end - c) + std::abs(r_end - r);
    for (;;) {
      const bool last = steps == 0;
      const std::size_t i = Index(c, r);
      if (last && hit) {
        if (hit_epoch[i] != epoch) {
          hit_epoch[i] = epoch;
          hit_list.push_back(i);
        }
        return;
      }
      if (free_epoch[i] != epoch) {
        free_epoch[i] = epoch;
        free_list.push_back(i);
      }
      if (last) return;
      if (t_u < t_v) {
        c += step_c;
        t_u += delta_u;
      } else {
        r += step_r;
        t_v += delta_v;
      }
      --steps;
      if (c < 0 || r < 0 || c >= cells || r >= cells) return;
    }
  }

  // Applies the marks to the voxel layer at map height z_m: a cell hit in this insertion is
  // updated as occupied only, as OctoMap's computeUpdate does. Lazy updates: inner nodes are not
  // refreshed and nothing is pruned, so every leaf stays one voxel and keeps its address until
  // the tree is rebuilt (Follow); nothing here reads inner nodes. The leaves of one layer are
  // remembered per window cell, so an update of a known voxel is one log-odds addition
  // (OctoMap's updateNodeLogOdds, with its clamping) instead of two root-to-leaf descents
  // (updateNode searches first, then descends again).
  // `remember`: keep the leaves of this layer (the lidar's); the few cells of an IR ray are
  // updated through OctoMap's own descent instead, which leaves the lidar layer's memory alone.
  void Commit(double z_m, bool remember) {
    const octomap::key_type kz = tree->coordToKey(z_m);
    if (!remember) {
      for (const std::size_t i : free_list) {
        if (hit_epoch[i] != epoch) tree->updateNode(KeyOf(i, kz), false, true);
      }
      for (const std::size_t i : hit_list) tree->updateNode(KeyOf(i, kz), true, true);
      return;
    }
    if (kz != leaf_kz) {
      std::fill(leaf.begin(), leaf.end(), nullptr);
      leaf_kz = kz;
    }
    const float hit_log = tree->getProbHitLog();
    const float miss_log = tree->getProbMissLog();
    const auto update = [&](std::size_t i, bool occupied) {
      octomap::OcTreeNode*& node = leaf[i];
      if (node == nullptr) {
        const octomap::OcTreeKey key = KeyOf(i, kz);
        node = tree->search(key);
        if (node == nullptr) {
          node = tree->updateNode(key, occupied, true);
          return;
        }
      }
      tree->updateNodeLogOdds(node, occupied ? hit_log : miss_log);
    };
    for (const std::size_t i : free_list) {
      if (hit_epoch[i] != epoch) update(i, false);
    }
    for (const std::size_t i : hit_list) update(i, true);
  }

  octomap::OcTreeKey KeyOf(std::size_t i, octomap::key_type kz) const {
    const int col = static_cast<int>(i % static_cast<std::size_t>(cells));
    const int row = static_cast<int>(i / static_cast<std::size_t>(cells));
    return {static_cast<octomap::key_type>(gx0 + col + kKeyOffset),
            static_cast<octomap::key_type>(gy0 + row + kKeyOffset), kz};
  }

  // Forgets the remembered leaves (the tree or the window changed).
  void ForgetLeaves() {
    std::fill(leaf.begin(), leaf.end(), nullptr);
    leaf_kz = kNoLayer;
  }

  bool KeyRangeOk(double x_m, double y_m, double z_m) const {
    const double limit = (kKeyOffset - 1) * res;
    return std::abs(x_m) < limit && std::abs(y_m) < limit && std::abs(z_m) < limit;
  }

  Options options;
  std::unique_ptr<octomap::OcTree> tree;
  double res;
  int cells;
  int gx0 = 0;  // window lower-left cell, in units of floor(map / res)
  int gy0 = 0;
  std::uint32_t epoch = 0;
  std::vector<std::uint32_t> free_epoch;
  std::vector<std::uint32_t> hit_epoch;
  std::vector<std::size_t> free_list;
  std::vector<std::size_t> hit_list;
  static constexpr octomap::key_type kNoLayer = 0;  // key 0 is 1638 m below the map origin
  std::vector<octomap::OcTreeNode*> leaf;           // per window cell: its voxel in layer leaf_kz
  octomap::key_type leaf_kz = kNoLayer;
  std::vector<ObstaclePoint> obstacles;
};

LocalCostmap::LocalCostmap(const Options& options, std::unique_ptr<Impl> impl)
    : options_(options), cells_(impl->cells), impl_(std::move(impl)) {}
LocalCostmap::LocalCostmap(LocalCostmap&&) noexcept = default;
LocalCostmap& LocalCostmap::operator=(LocalCostmap&&) noexcept = default;
LocalCostmap::~LocalCostmap() = default;

core::StatusOr<LocalCostmap> LocalCostmap::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  const int n =
      std::max(1, static_cast<int>(std::lround(options.window_size_m / options.resolution_m)));
  return LocalCostmap(options, std::make_unique<Impl>(options, n));
}

double LocalCostmap::window_origin_x_m() const { return impl_->gx0 * impl_->res; }
double LocalCostmap::window_origin_y_m() const { return impl_->gy0 * impl_->res; }
std::size_t LocalCostmap::NumLeafNodes() const { return impl_->tree->getNumLeafNodes(); }
std::size_t LocalCostmap::NumObstaclePoints() const { return impl_->obstacles.size(); }

bool LocalCostmap::Follow(double x_m, double y_m) {
  if (!std::isfinite(x_m) || !std::isfinite(y_m) || !impl_->KeyRangeOk(x_m, y_m, 0.0)) {
    return false;
  }
  Impl& m = *impl_;
  const double half_m = 0.5 * cells_ * m.res;
  const double cx = m.gx0 * m.res + half_m;
  const double cy = m.gy0 * m.res + half_m;
  if (std::max(std::abs(x_m - cx), std::abs(y_m - cy)) <= options_.recenter_distance_m) {
    return false;
  }
  const int gx0 = static_cast<int>(std::floor(x_m / m.res)) - cells_ / 2;
  const int gy0 = static_cast<int>(std::floor(y_m / m.res)) - cells_ / 2;
  if (gx0 == m.gx0 && gy0 == m.gy0) return false;
  m.gx0 = gx0;
  m.gy0 = gy0;

  // Keep the leaves inside the new window: copied into a fresh tree (OctoMap 1.9's deleteNode
  // frees an emptied inner node without its child array, so cropping in place is unsafe).
  const int kx_lo = gx0 + kKeyOffset;
  const int ky_lo = gy0 + kKeyOffset;
  auto kept = Impl::NewTree(m.options);
  for (auto it = m.tree->begin_leafs(), end = m.tree->end_leafs(); it != end; ++it) {
    const octomap::OcTreeKey key = it.getKey();
    const int kx = key[0];
    const int ky = key[1];
    if (kx >= kx_lo && kx < kx_lo + cells_ && ky >= ky_lo && ky < ky_lo + cells_) {
      kept->setNodeValue(key, it->getLogOdds(), true);
    }
  }
  m.tree = std::move(kept);
  m.ForgetLeaves();

  const double x_lo = gx0 * m.res;
  const double y_lo = gy0 * m.res;
  const double x_hi = x_lo + cells_ * m.res;
  const double y_hi = y_lo + cells_ * m.res;
  std::erase_if(m.obstacles, [&](const ObstaclePoint& p) {
    return !(p.map.x() >= x_lo && p.map.x() < x_hi && p.map.y() >= y_lo && p.map.y() < y_hi);
  });
  return true;
}

core::Status LocalCostmap::InsertScan(const LidarScan& scan, const SensorPose2d& map_from_sensor) {
  if (scan.angles_rad.size() != scan.ranges_m.size()) {
    return core::InvalidArgumentError("scan has " + std::to_string(scan.angles_rad.size()) +
                                      " angles but " + std::to_string(scan.ranges_m.size()) +
                                      " ranges");
  }
  if (!Finite(map_from_sensor)) return core::InvalidArgumentError("sensor pose is not finite");
  Impl& m = *impl_;
  if (!m.KeyRangeOk(map_from_sensor.x_m, map_from_sensor.y_m, map_from_sensor.z_m)) {
    return core::InvalidArgumentError("sensor pose is outside the octree's key range");
  }
  if (scan.ranges_m.empty()) return core::Status::Ok();
  m.Begin();
  const double sx = map_from_sensor.x_m;
  const double sy = map_from_sensor.y_m;
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const double angle_rad = static_cast<double>(scan.angles_rad[i]);
    if (!std::isfinite(angle_rad)) continue;
    const double range_m = static_cast<double>(scan.ranges_m[i]);
    const bool no_return =
        !std::isfinite(range_m) || range_m <= 0.0 || range_m > options_.max_range_m;
    double length_m = range_m;
    if (no_return) {
      if (options_.no_return_clear_range_m <= 0.0) continue;
      length_m = options_.no_return_clear_range_m;
    } else if (range_m < options_.min_range_m) {
      continue;
    }
    const double a = map_from_sensor.yaw_rad + angle_rad;
    m.MarkRay(sx, sy, sx + length_m * std::cos(a), sy + length_m * std::sin(a), !no_return);
  }
  m.Commit(map_from_sensor.z_m, true);
  return core::Status::Ok();
}

core::Status LocalCostmap::InsertIr(const IrReading& reading, const Pose2d& map_from_base) {
  const double c = std::cos(map_from_base.yaw_rad);
  const double s = std::sin(map_from_base.yaw_rad);
  SensorPose2d sensor;
  sensor.x_m = map_from_base.x_m + c * reading.mount_x_m - s * reading.mount_y_m;
  sensor.y_m = map_from_base.y_m + s * reading.mount_x_m + c * reading.mount_y_m;
  sensor.yaw_rad = map_from_base.yaw_rad + reading.mount_yaw_rad;
  sensor.z_m = reading.mount_z_m;
  if (!Finite(sensor)) return core::InvalidArgumentError("IR sensor pose is not finite");
  Impl& m = *impl_;
  if (!m.KeyRangeOk(sensor.x_m, sensor.y_m, sensor.z_m)) {
    return core::InvalidArgumentError("IR sensor pose is outside the octree's key range");
  }
  const double r = reading.range_m;
  if (std::isnan(r) || (r > 0.0 && r < options_.ir_min_range_m)) return core::Status::Ok();
  const bool nothing_seen = !std::isfinite(r) || r <= 0.0 || r > options_.ir_max_range_m;
  const double length_m = nothing_seen ? options_.ir_max_range_m : r;
  m.Begin();
  m.MarkRay(sensor.x_m, sensor.y_m, sensor.x_m + length_m * std::cos(sensor.yaw_rad),
            sensor.y_m + length_m * std::sin(sensor.yaw_rad), !nothing_seen);
  m.Commit(sensor.z_m, false);
  return core::Status::Ok();
}

void LocalCostmap::AddObstaclePoints(const std::vector<Eigen::Vector2d>& map_points,
                                     core::TimeUs sample_time_us) {
  Impl& m = *impl_;
  const double x_lo = window_origin_x_m();
  const double y_lo = window_origin_y_m();
  const double edge_m = cells_ * m.res;
  for (const Eigen::Vector2d& p : map_points) {
    if (!p.allFinite()) continue;
    if (!(p.x() >= x_lo && p.x() < x_lo + edge_m && p.y() >= y_lo && p.y() < y_lo + edge_m)) {
      continue;
    }
    m.obstacles.push_back({p, sample_time_us});
  }
  // Forget what is too old even for the newest sample.
  const auto max_age_us = static_cast<core::TimeUs>(options_.obstacle_max_age_s * 1e6);
  std::erase_if(m.obstacles, [&](const ObstaclePoint& o) {
    return sample_time_us - o.sample_time_us > max_age_us;
  });
}

Costmap2d LocalCostmap::Project(core::TimeUs now_us) const {
  const Impl& m = *impl_;
  const int n = cells_;
  const double res = m.res;
  Costmap2d grid;
  grid.width = n;
  grid.height = n;
  grid.resolution_m = res;
  grid.origin_x_m = m.gx0 * res;
  grid.origin_y_m = m.gy0 * res;
  grid.cells.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(n), Costmap2d::kUnknown);

  // 1. Columns of the height band: lethal if any voxel is occupied, else free if any is known.
  const octomap::OcTreeKey key_min(static_cast<octomap::key_type>(m.gx0 + kKeyOffset),
                                   static_cast<octomap::key_type>(m.gy0 + kKeyOffset),
                                   m.tree->coordToKey(options_.min_z_m));
  const octomap::OcTreeKey key_max(static_cast<octomap::key_type>(m.gx0 + kKeyOffset + n - 1),
                                   static_cast<octomap::key_type>(m.gy0 + kKeyOffset + n - 1),
                                   m.tree->coordToKey(options_.max_z_m));
  for (auto it = m.tree->begin_leafs_bbx(key_min, key_max), end = m.tree->end_leafs_bbx();
       it != end; ++it) {
    const octomap::OcTreeKey key = it.getKey();
    const int col = key[0] - kKeyOffset - m.gx0;
    const int row = key[1] - kKeyOffset - m.gy0;
    if (col < 0 || row < 0 || col >= n || row >= n) continue;
    std::uint8_t& cell = grid.cells[m.Index(col, row)];
    if (m.tree->isNodeOccupied(*it)) {
      cell = Costmap2d::kLethal;
    } else if (cell == Costmap2d::kUnknown) {
      cell = Costmap2d::kFree;
    }
  }
  // 2. Obstacle points that are young enough.
  const auto max_age_us = static_cast<core::TimeUs>(options_.obstacle_max_age_s * 1e6);
  for (const ObstaclePoint& o : m.obstacles) {
    if (now_us - o.sample_time_us > max_age_us) continue;
    int col = 0;
    int row = 0;
    if (grid.CellOf(o.map.x(), o.map.y(), &col, &row)) {
      grid.cells[m.Index(col, row)] = Costmap2d::kLethal;
    }
  }

  // 3. Inflation: exact Euclidean distance (cell centre to obstacle cell centre) to the nearest
  // lethal cell (Felzenszwalb & Huttenlocher via OpenCV's DIST_MASK_PRECISE).
  cv::Mat not_obstacle(n, n, CV_8U);
  bool any_obstacle = false;
  for (int row = 0; row < n; ++row) {
    auto* out = not_obstacle.ptr<std::uint8_t>(row);
    for (int col = 0; col < n; ++col) {
      const bool lethal = grid.cells[m.Index(col, row)] == Costmap2d::kLethal;
      any_obstacle = any_obstacle || lethal;
      out[col] = lethal ? 0 : 255;
    }
  }
  if (!any_obstacle) return grid;
  cv::Mat distance_cells;
  cv::distanceTransform(not_obstacle, distance_cells, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  const double inscribed = options_.inscribed_radius_m;
  const double inflation = options_.inflation_radius_m;
  for (int row = 0; row < n; ++row) {
    const auto* d = distance_cells.ptr<float>(row);
    for (int col = 0; col < n; ++col) {
      std::uint8_t& cell = grid.cells[m.Index(col, row)];
      if (cell == Costmap2d::kLethal) continue;
      const double d_m = static_cast<double>(d[col]) * res;
      if (d_m > inflation) continue;
      if (d_m <= inscribed) {
        cell = Costmap2d::kInscribed;
      } else if (cell == Costmap2d::kFree) {
        const double cost = (Costmap2d::kInscribed - 1) *
                            std::exp(-options_.cost_scaling_per_m * (d_m - inscribed));
        cell = static_cast<std::uint8_t>(std::lround(cost));
      }
    }
  }
  return grid;
}

}  // namespace autopilot::mapping
