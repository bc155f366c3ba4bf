#pragma once
// A local 3D occupancy map (an OctoMap octree) fed with 2D lidar scans and read back as a 2D
// occupancy grid over a square window around a point.
//
// Units and frames: metres and radians, SI. Scans are in the sensor frame (x forward, y left,
// beam angle counter-clockwise from x); the sensor pose is given in the ENU `map` frame as
// x, y, yaw plus the height of the scan plane above the map's z = 0. Grids are in `map`.
//
// Thread safety: none. One thread owns an OccupancyWindow; ProjectWindow() is const and may run
// concurrently with other const calls only.
//
// Edges: an empty scan changes nothing. A beam with range NaN, inf, <= 0 or > max_range_m is a
// no-return: it clears cells up to max_range_m and marks nothing (if no_return_clears). A beam
// shorter than min_range_m is dropped. A scan whose sizes disagree or whose pose is not finite is
// refused whole and the map is left unchanged. Points outside the octree's key range (about
// +-32768 voxels from the origin) are dropped by OctoMap. The map is never cropped: a campus
// drive stays small in an octree, and Clear() starts over.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/mapping/scan_types.hpp"

namespace autopilot::mapping {

// Row-major 2D grid as in ROS nav_msgs/OccupancyGrid: cell (col, row) covers
// [origin_x_m + col * resolution_m, + resolution_m) x [origin_y_m + row * resolution_m, ...),
// index row * width + col, row 0 at the lowest y.
struct OccupancyGrid2d {
  static constexpr int8_t kUnknown = -1;
  static constexpr int8_t kFree = 0;
  static constexpr int8_t kOccupied = 100;

  int width = 0;   // cells along map x
  int height = 0;  // cells along map y
  double resolution_m = 0.0;
  double origin_x_m = 0.0;  // map x of the lower-left corner of cell (0, 0)
  double origin_y_m = 0.0;
  std::vector<int8_t> cells;

  // Cell value at a map point; kUnknown outside the grid.
  int8_t At(double x_m, double y_m) const;
};

class OccupancyWindow {
 public:
  struct Options {
    double resolution_m = 0.05;       // voxel edge, (0, 1]
    double max_range_m = 10.0;        // beams are ray-cast up to this range, (min_range_m, 100]
    double min_range_m = 0.12;        // shorter returns are dropped, [0, max_range_m)
    bool no_return_clears = true;     // no-return beams clear up to max_range_m; off for black
                                      // or glass surroundings that swallow the beam
    double prob_hit = 0.7;            // P(occupied | return in voxel), (0.5, 1)
    double prob_miss = 0.4;           // P(occupied | beam through voxel), (0, 0.5)
    double clamp_min_prob = 0.12;     // lower clamp of a voxel's belief, (0, prob_miss]
    double clamp_max_prob = 0.97;     // upper clamp, [prob_hit, 1)
    double occupied_threshold = 0.5;  // belief above which a voxel is occupied, (0, 1)
    double window_size_m = 10.0;      // edge of the square grid ProjectWindow returns,
                                      // [resolution_m, 200]
    double min_z_m = 0.05;            // voxels in map z [min_z_m, max_z_m] project to the grid;
    double max_z_m = 2.0;             // min_z_m < max_z_m

    core::Status Validate() const;
  };

  // Fails with the reason when options.Validate() fails.
  static core::StatusOr<OccupancyWindow> Create(const Options& options);

  // Movable; a moved-from window must not be used.
  OccupancyWindow(OccupancyWindow&&) noexcept;
  OccupancyWindow& operator=(OccupancyWindow&&) noexcept;
  ~OccupancyWindow();

  // Ray-casts every beam from the sensor; see the header comment for no-returns and refusals.
  core::Status InsertScan(const LidarScan& scan, const SensorPose2d& map_from_sensor);

  // Same, for returns already converted to points in the sensor frame (every point is a return).
  core::Status InsertEndpoints(const std::vector<Eigen::Vector2f>& endpoints_sensor,
                               const SensorPose2d& map_from_sensor);

  // Grid of window_size_m around (center_x_m, center_y_m), cells aligned with the voxels. A
  // cell is occupied if any voxel above it in [min_z_m, max_z_m] is, free if any is known free,
  // unknown otherwise.
  OccupancyGrid2d ProjectWindow(double center_x_m, double center_y_m) const;

  void Clear();
  // Leaves of the octree (a size measure; 0 after Clear()).
  std::size_t NumLeafNodes() const;
  const Options& options() const { return options_; }

 private:
  struct Impl;
  OccupancyWindow(const Options& options, std::unique_ptr<Impl> impl);

  Options options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::mapping
