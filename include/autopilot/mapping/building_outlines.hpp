#pragma once
// The walls the lidar can see that the map knows of: every building=* way of an OSM map (not
// building=no), as a closed ring in the site's ENU frame, for map-relative localisation
// (estimation::MapMatcher). OSM building outlines are drawn from aerial imagery and are usually
// within a metre of the real walls; on the bundled campus the simulator builds its walls from the
// same ways, so there they are exact.
//
// Units: metres, ENU of `origin` (GeographicLib LocalCartesian, the frame of RouteGraph and the
// EKF). Thread-safety: a pure function. Edges: ways with fewer than 3 known nodes are skipped and
// counted; multipolygon buildings (relations) are counted, not drawn; never throws.

#include <Eigen/Core>
#include <vector>

#include "autopilot/mapping/osm_map.hpp"
#include "autopilot/mapping/route_graph.hpp"

namespace autopilot::mapping {

struct BuildingOutlines {
  std::vector<std::vector<Eigen::Vector2d>> rings;  // closed: the last vertex is not repeated
  int skipped_ways = 0;                             // fewer than 3 nodes in the file
  int skipped_relations = 0;                        // building multipolygons
};

BuildingOutlines ExtractBuildingOutlines(const OsmMap& map, const GeoOrigin& origin);

}  // namespace autopilot::mapping
