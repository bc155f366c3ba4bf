#include "autopilot/mapping/costmap_message.hpp"

#include <cstddef>

namespace autopilot::mapping {

void FillCostmapMessage(const Costmap2d& grid, const autopilot::header_t& header,
                        autopilot::costmap_t* out) {
  out->header = header;
  out->resolution_m = static_cast<float>(grid.resolution_m);
  out->origin_x_m = grid.origin_x_m;
  out->origin_y_m = grid.origin_y_m;
  const bool consistent = grid.width >= 0 && grid.height >= 0 &&
                          grid.cells.size() == static_cast<std::size_t>(grid.width) *
                                                   static_cast<std::size_t>(grid.height);
  if (!consistent) {
    out->header.valid = false;
    out->width = 0;
    out->height = 0;
    out->num_cells = 0;
    out->cells.clear();
    return;
  }
  out->width = grid.width;
  out->height = grid.height;
  out->num_cells = grid.width * grid.height;
  out->cells = grid.cells;  // lcm byte is uint8_t: costs go as they are
}

}  // namespace autopilot::mapping
