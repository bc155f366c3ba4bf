#pragma once
// The edges of the surface the robot drives on, as the map describes it: every highway=* way
// buffered by half its type's width (round ends), and the surface car parks (amenity=parking,
// parking=surface or untagged), the same surface the site's way widths define for the
// simulator. Their outline is what the camera's road segmentation sees as the road's edge
// (asphalt against grass), for map-relative localisation across the way
// (estimation::MapMatcher with these rings as its "walls").
//
// Method: the surface is drawn into an OpenCV raster of `resolution_m` cells (thick lines with
// round caps, filled polygons) and its contours traced (findContours), each simplified to
// within one cell (approxPolyDP). The outline is within about half a cell of the exact union of
// the capsules.
//
// Units: metres, ENU of `origin` (the frame of RouteGraph and the EKF). Thread-safety: a pure
// function. Cost: one byte per cell of the map's bounding box (a 500 m campus at 0.1 m: 25 MB,
// ~0.2 s). Edges: a highway type without a width, or width 0 (steps), is not drivable; ways with
// fewer than 2 known nodes are skipped and counted; a map without drivable ways gives no rings;
// a bounding box over 40 000 cells a side is refused (no rings, `too_large`); never throws.

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "autopilot/mapping/osm_map.hpp"
#include "autopilot/mapping/route_graph.hpp"

namespace autopilot::mapping {

struct DrivableEdges {
  std::vector<std::vector<Eigen::Vector2d>> rings;  // closed outlines: outer edges and holes
  // Per ring, its nesting: 0 the outline of a piece of surface, 1 a hole in it (a lawn inside a
  // loop of paths), 2 a piece of surface inside that hole, ... Even: the surface is inside.
  std::vector<int> depth;
  int ways = 0;            // drivable highway ways drawn
  int parking_areas = 0;   // surface car parks drawn
  int skipped_ways = 0;    // fewer than 2 known nodes
  bool too_large = false;  // the raster would be too big
};

DrivableEdges ExtractDrivableEdges(const OsmMap& map, const GeoOrigin& origin,
                                   const std::map<std::string, double>& way_width_m,
                                   double resolution_m = 0.1);

}  // namespace autopilot::mapping
