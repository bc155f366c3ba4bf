#pragma once
// A 2D costmap grid in the ROS costmap_2d cost convention, as the local costmap produces it and
// the local planner and controller read it.
//
// Units and frames: metres, ENU `map` frame. Cell (col, row) covers
// [origin_x_m + col * resolution_m, + resolution_m) x [origin_y_m + row * resolution_m, ...),
// index row * width + col, row 0 at the lowest y (as nav_msgs/OccupancyGrid).
// Costs: 0 free, 1..252 inflated (decaying with the distance to the nearest obstacle), 253
// inscribed (a footprint centred here touches an obstacle), 254 lethal (an obstacle in the cell),
// 255 unknown (never seen, or seen nothing).
// Thread-safety: a value type; const methods may run concurrently.
// Edges: points outside the grid (or a grid with no cells) read as kUnknown.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace autopilot::mapping {

struct Costmap2d {
  static constexpr std::uint8_t kFree = 0;
  static constexpr std::uint8_t kInscribed = 253;
  static constexpr std::uint8_t kLethal = 254;
  static constexpr std::uint8_t kUnknown = 255;

  int width = 0;   // cells along map x
  int height = 0;  // cells along map y
  double resolution_m = 0.0;
  double origin_x_m = 0.0;  // map x of the lower-left corner of cell (0, 0)
  double origin_y_m = 0.0;
  std::vector<std::uint8_t> cells;

  // Cell holding the map point; false (and *col, *row untouched) outside the grid.
  bool CellOf(double x_m, double y_m, int* col, int* row) const;
  // Cost at a map point; kUnknown outside the grid.
  std::uint8_t At(double x_m, double y_m) const;
  std::uint8_t AtCell(int col, int row) const {
    return cells[static_cast<std::size_t>(row) * static_cast<std::size_t>(width) +
                 static_cast<std::size_t>(col)];
  }
  // Map coordinates of a cell centre.
  double CellCentreX(int col) const { return origin_x_m + (col + 0.5) * resolution_m; }
  double CellCentreY(int row) const { return origin_y_m + (row + 0.5) * resolution_m; }
};

}  // namespace autopilot::mapping
