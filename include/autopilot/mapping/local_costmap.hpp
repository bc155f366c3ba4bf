#pragma once
// The local costmap: a rolling square window of an OctoMap octree around the robot, fed with 2D
// lidar scans (ray-cast clearing), IR range readings and aged obstacle points, and projected to
// a 2D costmap inflated by the footprint (ROS costmap_2d convention, see costmap.hpp).
//
// Units and frames: SI (m, rad, us). Everything is in the ENU `map` frame except the IR sensor
// mount (base_link, REP 103: x forward, y left) and scan beams (sensor frame, angle
// counter-clockwise from the sensor's x). The window is axis-aligned in `map`, its edges on voxel
// faces; moving it keeps every cell at its map position and drops what falls outside.
//
// Thread-safety: none. One thread owns a LocalCostmap; Project() is const and may run
// concurrently with other const calls only.
//
// Edges:
// - Rays are cut at the window's edge; nothing outside the window is stored.
// - A lidar beam with range NaN, inf, <= 0 or > max_range_m is a no-return: it clears the cells
//   out to no_return_clear_range_m (0: not at all) and marks nothing. A return shorter than
//   min_range_m is dropped. A scan whose sizes disagree, or a non-finite pose, is refused whole
//   (InvalidArgument) and the map is left unchanged. An empty scan changes nothing.
// - IR: a reading in [ir_min_range_m, ir_max_range_m] clears the ray and marks its end; a reading
//   beyond ir_max_range_m (or inf / 0, "nothing seen") clears out to ir_max_range_m; a reading
//   below ir_min_range_m or NaN is dropped (the SHARP sensors fold back below their minimum).
// - Obstacle points are lethal until obstacle_max_age_s after their sample time; points with a
//   future sample time count as new. Non-finite points are dropped.
// - The octree's key range is +-32768 voxels around map (0, 0) (+-1638 m at 5 cm): beyond it
//   inserts are refused with OutOfRange-like InvalidArgument.
// - Free space only clears a cell after enough misses (OctoMap log-odds): with the defaults a
//   ghost seen once clears on the third scan that sees through it.

#include <Eigen/Core>
#include <cstddef>
#include <memory>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/mapping/costmap.hpp"
#include "autopilot/mapping/scan_types.hpp"

namespace autopilot::mapping {

// A robot pose in the map frame (base_link origin and heading).
struct Pose2d {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

// One IR range reading and where its sensor sits on the robot.
struct IrReading {
  double range_m = 0.0;    // measured distance along the sensor axis, m
  double mount_x_m = 0.0;  // sensor position in base_link, m
  double mount_y_m = 0.0;
  double mount_yaw_rad = 0.0;  // sensor axis in base_link, rad (0 = forward)
  double mount_z_m = 0.1;      // height above map z = 0, m
};

class LocalCostmap {
 public:
  struct Options {
    double window_size_m = 20.0;       // edge of the square window, [1, 200]
    double resolution_m = 0.05;        // voxel and cell edge, [0.01, 1]
    double recenter_distance_m = 1.0;  // the window follows once the robot is farther than this
                                       // from its centre (Chebyshev), [0, window_size_m / 4]
    // Lidar.
    double max_range_m = 10.0;             // returns beyond are no-returns, (min_range_m, 100]
    double min_range_m = 0.12;             // shorter returns are dropped, [0, max_range_m)
    double no_return_clear_range_m = 4.0;  // no-return beams clear this far, [0, max_range_m];
                                           // 0 for surroundings that swallow the beam
    // Occupancy beliefs (OctoMap log-odds update).
    double prob_hit = 0.7;            // (0.5, 1)
    double prob_miss = 0.4;           // (0, 0.5)
    double clamp_min_prob = 0.12;     // (0, prob_miss]
    double clamp_max_prob = 0.97;     // [prob_hit, 1)
    double occupied_threshold = 0.5;  // (0, 1)
    // IR (SHARP GP2Y0A41: 4-30 cm).
    double ir_min_range_m = 0.04;  // [0, ir_max_range_m)
    double ir_max_range_m = 0.30;  // (ir_min_range_m, 2]
    // Obstacle points from other layers (the camera later).
    double obstacle_max_age_s = 1.0;  // (0, 60]
    // Height band projected to the grid, map z, m: min_z_m < max_z_m.
    double min_z_m = 0.02;
    double max_z_m = 1.5;
    // Inflation (ROS costmap_2d inflation layer): cells within inscribed_radius_m of an
    // obstacle cost 253; out to inflation_radius_m the cost is
    // 252 * exp(-cost_scaling_per_m * (d - inscribed_radius_m)), rounded; 0 beyond.
    double inscribed_radius_m = 0.17;  // half the chassis width, [0, inflation_radius_m]
    double inflation_radius_m = 0.60;  // [inscribed_radius_m, 5]
    double cost_scaling_per_m = 10.0;  // [0, 100]

    core::Status Validate() const;
  };

  // Fails with the reason when options.Validate() fails. The window starts centred on (0, 0).
  static core::StatusOr<LocalCostmap> Create(const Options& options);

  LocalCostmap(LocalCostmap&&) noexcept;
  LocalCostmap& operator=(LocalCostmap&&) noexcept;
  ~LocalCostmap();

  // Moves the window if the robot at (x_m, y_m) is farther than recenter_distance_m from its
  // centre; drops cells and obstacle points that leave it. Returns true when it moved.
  // A non-finite position is ignored (false).
  bool Follow(double x_m, double y_m);

  // Ray-casts every beam from the sensor into the window; see the header comment for edges.
  core::Status InsertScan(const LidarScan& scan, const SensorPose2d& map_from_sensor);
  // One IR reading from a sensor mounted on the robot at map_from_base.
  core::Status InsertIr(const IrReading& reading, const Pose2d& map_from_base);
  // Obstacle points in the map frame measured at sample_time_us; lethal until they age out.
  void AddObstaclePoints(const std::vector<Eigen::Vector2d>& map_points,
                         core::TimeUs sample_time_us);

  // The window as an inflated costmap, obstacle points younger than obstacle_max_age_s at now_us
  // included. Unknown cells stay 255 unless within the inscribed radius of an obstacle (253).
  Costmap2d Project(core::TimeUs now_us) const;

  // Map x, y of the window's lower-left corner and its edge in cells.
  double window_origin_x_m() const;
  double window_origin_y_m() const;
  int window_cells() const { return cells_; }
  std::size_t NumLeafNodes() const;
  std::size_t NumObstaclePoints() const;
  const Options& options() const { return options_; }

 private:
  struct Impl;
  LocalCostmap(const Options& options, std::unique_ptr<Impl> impl);

  Options options_;
  int cells_ = 0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::mapping
