#include "autopilot/mapping/occupancy_window.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace autopilot::mapping {
namespace {

bool InOpen(double v, double lo, double hi) { return v > lo && v < hi; }

core::Status CheckPose(const SensorPose2d& p) {
  if (std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.yaw_rad) &&
      std::isfinite(p.z_m)) {
    return core::Status::Ok();
  }
  return core::InvalidArgumentError("sensor pose is not finite");
}

}  // namespace

int8_t OccupancyGrid2d::At(double x_m, double y_m) const {
  if (resolution_m <= 0.0) return kUnknown;
  const double col = std::floor((x_m - origin_x_m) / resolution_m);
  const double row = std::floor((y_m - origin_y_m) / resolution_m);
  if (!(col >= 0.0 && row >= 0.0 && col < width && row < height)) return kUnknown;
  return cells[static_cast<std::size_t>(row) * static_cast<std::size_t>(width) +
               static_cast<std::size_t>(col)];
}

core::Status OccupancyWindow::Options::Validate() const {
  auto bad = [](const std::string& what) {
    return core::InvalidArgumentError("mapping::OccupancyWindow::Options: " + what);
  };
  if (!(resolution_m > 0.0 && resolution_m <= 1.0)) return bad("resolution_m must be in (0, 1]");
  if (!(min_range_m >= 0.0)) return bad("min_range_m must be >= 0");
  if (!(max_range_m > min_range_m && max_range_m <= 100.0)) {
    return bad("max_range_m must be in (min_range_m, 100]");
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
  if (!(window_size_m >= resolution_m && window_size_m <= 200.0)) {
    return bad("window_size_m must be in [resolution_m, 200]");
  }
  if (!(std::isfinite(min_z_m) && std::isfinite(max_z_m) && min_z_m < max_z_m)) {
    return bad("min_z_m must be < max_z_m");
  }
  return core::Status::Ok();
}

struct OccupancyWindow::Impl {
  explicit Impl(const Options& o) : tree(o.resolution_m) {
    tree.setProbHit(o.prob_hit);
    tree.setProbMiss(o.prob_miss);
    tree.setClampingThresMin(o.clamp_min_prob);
    tree.setClampingThresMax(o.clamp_max_prob);
    tree.setOccupancyThres(o.occupied_threshold);
  }

  // Points within max_range_m are returns; points beyond it are no-returns.
  void Insert(const octomap::Pointcloud& cloud, const octomap::point3d& origin,
              double max_range_m) {
    if (cloud.size() == 0) return;
    // insertPointCloud clears the ray and marks the endpoint of every point within max range,
    // and only clears up to max range for points beyond it (OccupancyOcTreeBase::computeUpdate).
    tree.insertPointCloud(cloud, origin, max_range_m);
  }

  octomap::OcTree tree;
};

OccupancyWindow::OccupancyWindow(const Options& options, std::unique_ptr<Impl> impl)
    : options_(options), impl_(std::move(impl)) {}
OccupancyWindow::OccupancyWindow(OccupancyWindow&&) noexcept = default;
OccupancyWindow& OccupancyWindow::operator=(OccupancyWindow&&) noexcept = default;
OccupancyWindow::~OccupancyWindow() = default;

core::StatusOr<OccupancyWindow> OccupancyWindow::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return OccupancyWindow(options, std::make_unique<Impl>(options));
}

core::Status OccupancyWindow::InsertScan(const LidarScan& scan,
                                         const SensorPose2d& map_from_sensor) {
  if (scan.angles_rad.size() != scan.ranges_m.size()) {
    return core::InvalidArgumentError("scan has " + std::to_string(scan.angles_rad.size()) +
                                      " angles but " + std::to_string(scan.ranges_m.size()) +
                                      " ranges");
  }
  AUTOPILOT_RETURN_IF_ERROR(CheckPose(map_from_sensor));

  // A no-return endpoint is put just past max range, so OctoMap clears up to max range only.
  const double no_return_range_m = options_.max_range_m + 2.0 * options_.resolution_m;
  const auto z = static_cast<float>(map_from_sensor.z_m);
  octomap::Pointcloud cloud;
  cloud.reserve(scan.ranges_m.size());
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const double angle_rad = static_cast<double>(scan.angles_rad[i]);
    if (!std::isfinite(angle_rad)) continue;
    double range_m = static_cast<double>(scan.ranges_m[i]);
    const bool no_return =
        !std::isfinite(range_m) || range_m <= 0.0 || range_m > options_.max_range_m;
    if (no_return) {
      if (!options_.no_return_clears) continue;
      range_m = no_return_range_m;
    } else if (range_m < options_.min_range_m) {
      continue;
    }
    const double a = map_from_sensor.yaw_rad + angle_rad;
    cloud.push_back(static_cast<float>(map_from_sensor.x_m + range_m * std::cos(a)),
                    static_cast<float>(map_from_sensor.y_m + range_m * std::sin(a)), z);
  }
  const octomap::point3d origin(static_cast<float>(map_from_sensor.x_m),
                                static_cast<float>(map_from_sensor.y_m), z);
  impl_->Insert(cloud, origin, options_.max_range_m);
  return core::Status::Ok();
}

core::Status OccupancyWindow::InsertEndpoints(const std::vector<Eigen::Vector2f>& endpoints_sensor,
                                              const SensorPose2d& map_from_sensor) {
  AUTOPILOT_RETURN_IF_ERROR(CheckPose(map_from_sensor));
  const double c = std::cos(map_from_sensor.yaw_rad);
  const double s = std::sin(map_from_sensor.yaw_rad);
  const auto z = static_cast<float>(map_from_sensor.z_m);
  octomap::Pointcloud cloud;
  cloud.reserve(endpoints_sensor.size());
  for (const Eigen::Vector2f& p : endpoints_sensor) {
    if (!p.allFinite()) continue;
    const double px = static_cast<double>(p.x());
    const double py = static_cast<double>(p.y());
    if (std::hypot(px, py) < options_.min_range_m) continue;
    cloud.push_back(static_cast<float>(map_from_sensor.x_m + c * px - s * py),
                    static_cast<float>(map_from_sensor.y_m + s * px + c * py), z);
  }
  const octomap::point3d origin(static_cast<float>(map_from_sensor.x_m),
                                static_cast<float>(map_from_sensor.y_m), z);
  impl_->Insert(cloud, origin, options_.max_range_m);
  return core::Status::Ok();
}

OccupancyGrid2d OccupancyWindow::ProjectWindow(double center_x_m, double center_y_m) const {
  const double res = impl_->tree.getResolution();
  const int n = std::max(1, static_cast<int>(std::lround(options_.window_size_m / res)));
  OccupancyGrid2d grid;
  grid.width = n;
  grid.height = n;
  grid.resolution_m = res;
  // Voxel faces lie on multiples of the resolution (OcTreeKey = floor(coord / res) + 2^15), so
  // the grid origin is snapped to them and every cell sits under one column of voxels.
  grid.origin_x_m = std::floor((center_x_m - 0.5 * n * res) / res + 0.5) * res;
  grid.origin_y_m = std::floor((center_y_m - 0.5 * n * res) / res + 0.5) * res;
  grid.cells.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(n),
                    OccupancyGrid2d::kUnknown);
  if (!std::isfinite(center_x_m) || !std::isfinite(center_y_m)) return grid;

  // Box corners a quarter voxel inside the window so the key range is exactly the window's.
  const double inset = 0.25 * res;
  const double max_x = grid.origin_x_m + n * res;
  const double max_y = grid.origin_y_m + n * res;
  const octomap::point3d box_min(static_cast<float>(grid.origin_x_m + inset),
                                 static_cast<float>(grid.origin_y_m + inset),
                                 static_cast<float>(options_.min_z_m));
  const octomap::point3d box_max(static_cast<float>(max_x - inset),
                                 static_cast<float>(max_y - inset),
                                 static_cast<float>(options_.max_z_m));
  const octomap::OcTree& tree = impl_->tree;
  for (auto it = tree.begin_leafs_bbx(box_min, box_max), end = tree.end_leafs_bbx(); it != end;
       ++it) {
    // A pruned leaf spans several cells; clip its footprint to the window.
    const double half = 0.5 * it.getSize();
    const auto to_index = [res](double v) { return static_cast<int>(std::lround(v / res)); };
    const int col_begin = std::max(0, to_index(it.getX() - half - grid.origin_x_m));
    const int col_end = std::min(n, to_index(it.getX() + half - grid.origin_x_m));
    const int row_begin = std::max(0, to_index(it.getY() - half - grid.origin_y_m));
    const int row_end = std::min(n, to_index(it.getY() + half - grid.origin_y_m));
    const int8_t value =
        tree.isNodeOccupied(*it) ? OccupancyGrid2d::kOccupied : OccupancyGrid2d::kFree;
    for (int row = row_begin; row < row_end; ++row) {
      for (int col = col_begin; col < col_end; ++col) {
        int8_t& cell = grid.cells[static_cast<std::size_t>(row) * static_cast<std::size_t>(n) +
                                  static_cast<std::size_t>(col)];
        cell = std::max(cell, value);  // occupied (100) > free (0) > unknown (-1)
      }
    }
  }
  return grid;
}

void OccupancyWindow::Clear() { impl_->tree.clear(); }

std::size_t OccupancyWindow::NumLeafNodes() const { return impl_->tree.getNumLeafNodes(); }

}  // namespace autopilot::mapping
