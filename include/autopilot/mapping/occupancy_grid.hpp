#pragma once
// A 2D occupancy grid built from lidar scans at known poses (the lidar SLAM's), written in the
// layout ROS's map_server reads: an 8-bit PGM (occupied 0, free 254, unknown 205) and a YAML
// file with its resolution, origin and thresholds.
//
// Each beam lowers the log-odds of the cells it passes (`miss_log_odds`) and raises the one it
// ends in (`hit_log_odds`), clamped to +-`clamp_log_odds`; a cell is occupied above
// `occupied_thresh`, free below `free_thresh` (probabilities), unknown otherwise or unseen.
// Units and frames: metres; poses (x, y, yaw) of the sensor in the map frame, points in the
// sensor frame. Cell (0, 0) is the grid's lower-left corner at `origin`; the PGM's first row is
// its top (largest y), as map_server expects.
// Thread-safety: a built grid is immutable. Edges: non-finite poses or points are skipped;
// points beyond `max_range_m` are cut there and mark no hit; a grid over `max_cells` is refused.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::mapping {

class OccupancyGrid {
 public:
  struct Options {
    double resolution_m = 0.05;     // Cell edge, [0.005, 10].
    double hit_log_odds = 0.85;     // (0, 10].
    double miss_log_odds = -0.4;    // [-10, 0).
    double clamp_log_odds = 3.5;    // (0, 50].
    double occupied_thresh = 0.65;  // (free_thresh, 1).
    double free_thresh = 0.196;     // (0, occupied_thresh).
    double max_range_m = 50.0;      // (0, 1000].
    double margin_m = 1.0;          // Border round the scans' extent, [0, 100].
    std::int64_t max_cells = 100'000'000;
    core::Status Validate() const;
  };

  enum class Cell : std::uint8_t { kUnknown, kFree, kOccupied };

  // `poses[i]` = (x, y, yaw) of the sensor for `scans[i]`.
  static core::StatusOr<OccupancyGrid> Build(const std::vector<Eigen::Vector3d>& poses,
                                             const std::vector<std::vector<Eigen::Vector2d>>& scans,
                                             const Options& options);

  int width() const { return width_; }
  int height() const { return height_; }
  double resolution_m() const { return options_.resolution_m; }
  Eigen::Vector2d origin() const { return origin_; }  // Lower-left corner of cell (0, 0).
  Cell At(int ix, int iy) const;                      // kUnknown outside the grid.
  // Centres of the occupied cells, map frame.
  std::vector<Eigen::Vector2d> OccupiedCentres() const;
  // Every cell's class (static_cast<std::uint8_t>(Cell): 0 unknown, 1 free, 2 occupied),
  // row-major from the bottom row: width() x height().
  std::vector<std::uint8_t> CellClasses() const;

  // Writes DIR/NAME.pgm and DIR/NAME.yaml (the directory must exist).
  core::Status Write(const std::string& dir, const std::string& name = "map") const;

  // Reads a map in map_server's layout: the YAML (`image` relative to the YAML's folder,
  // `resolution`, `origin` [x, y, yaw], `negate`, `occupied_thresh`, `free_thresh`, `mode`
  // trinary or scale) and its image (PGM, PNG, ...; colour read as OpenCV's grey, alpha
  // ignored). A pixel's occupancy is (255 - value) / 255 (value / 255 with `negate`): occupied
  // above occupied_thresh, free below free_thresh, unknown between. NotFound for a missing
  // YAML; InvalidArgument, naming the YAML and the key, for a malformed one, an image that
  // cannot be read, a non-zero origin yaw (a rotated map) or mode raw.
  static core::StatusOr<OccupancyGrid> Read(const std::string& yaml_path);

 private:
  OccupancyGrid() = default;
  Options options_;
  int width_ = 0;
  int height_ = 0;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  std::vector<float> log_odds_;  // Row-major from the bottom row.
  std::vector<std::uint8_t> seen_;
};

// A map folder: the grid drawn from `scans` at `poses` (see Build) written as DIR/map.pgm and
// DIR/map.yaml, and the poses as DIR/trajectory.txt ("t_s x y yaw" a line, `times_s` parallel).
// Returns the grid, or the error.
core::StatusOr<OccupancyGrid> WriteMapFolder(const std::string& dir,
                                             const std::vector<double>& times_s,
                                             const std::vector<Eigen::Vector3d>& poses,
                                             const std::vector<std::vector<Eigen::Vector2d>>& scans,
                                             const OccupancyGrid::Options& options);

}  // namespace autopilot::mapping
