#pragma once
// A route kept off the buildings' walls. OSM ways are centre lines, and real ones are often drawn
// along a building's outline (a pavement traced against the facade, an outline traced 1 m too
// wide): followed as drawn, the car drives against the wall, every local plan slides away from
// it, and the proximity limit holds the car at a crawl. As a global planner's inflated costmap
// keeps its plan off the static walls, this moves each point of the route that lies within
// `clearance_m` of a wall (or inside a building) sideways, across the route, by the least that
// clears every wall by `clearance_m` (at most `max_shift_m`; where no move does, as in a passage
// narrower than twice the clearance, by the one that leaves the most room, if any leaves more);
// the shifts are smoothed along the route, and nothing within `fade_m` of either end moves (the
// start is where the car stands, the end is the delivery point).
//
// Units and frames: metres, the site's ENU map frame (walls and route alike). Thread safety: a
// built WallClearance is immutable; Apply is const. Cost: R-trees of wall segments and outlines;
// per route point within clearance_m of a wall, up to 2 max_shift_m / 0.05 m queries of the walls
// within clearance_m (a few ms for an 80 m route along a facade). Edges: no walls or a route
// shorter than two points gives the route back densified; non-finite points are kept as they
// are.

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::mapping {

class WallClearance {
 public:
  struct Options {
    double clearance_m = 0.8;  // wanted distance from a wall, (0, 5]
    double max_shift_m = 1.5;  // larger moves are not made, (0, 10]
    double step_m = 0.5;       // the route is densified to this, [0.05, 5]
    double fade_m = 3.0;       // no shift within this of either end, [0, 100]
    core::Status Validate() const;
  };

  // `rings`: closed building outlines (the last vertex not repeated), as ExtractBuildingOutlines.
  static core::StatusOr<WallClearance> Create(
      const std::vector<std::vector<Eigen::Vector2d>>& rings, const Options& options);
  WallClearance(WallClearance&&) noexcept;
  WallClearance& operator=(WallClearance&&) noexcept;
  ~WallClearance();

  std::vector<Eigen::Vector2d> Apply(const std::vector<Eigen::Vector2d>& route) const;
  // The distance from `p` to the nearest wall (negative inside a building); +inf without walls.
  double SignedDistance(const Eigen::Vector2d& p) const;

 private:
  struct Impl;
  explicit WallClearance(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::mapping
