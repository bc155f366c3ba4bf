#pragma once
// Conversion of a Costmap2d to its LCM message costmap_t (channel COSTMAP), the one place where
// the costmap meets the wire.
// Units and frames: as costmap.hpp (m, ENU map frame, ROS costmap_2d costs).
// Thread-safety: a pure function.
// Edges: a grid whose cell count disagrees with width * height (a broken invariant) is sent as
// an empty, invalid message (width = height = num_cells = 0, header.valid = false).

#include "autopilot/costmap_t.hpp"
#include "autopilot/header_t.hpp"
#include "autopilot/mapping/costmap.hpp"

namespace autopilot::mapping {

// Fills `out` from `grid`; the header is copied as given (the publisher sets its times and seq).
void FillCostmapMessage(const Costmap2d& grid, const autopilot::header_t& header,
                        autopilot::costmap_t* out);

}  // namespace autopilot::mapping
