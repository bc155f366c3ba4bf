#pragma once
// A site's map loaded for routing: the OSM file, its routable graph in the site's ENU frame, the
// A* router over it and the index of its named places, with the two queries every user of them
// makes: a goal ("lat,lon" or a place name) to lat/lon, and a route as map-frame points.
// Units: degrees (WGS84), metres (ENU `map`). Thread-safety: start-up code (file I/O); the
// loaded parts are read-only afterwards except the router's blocked edges (one owner).

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/mapping/osm_map.hpp"
#include "autopilot/mapping/places.hpp"
#include "autopilot/mapping/route_graph.hpp"
#include "autopilot/mapping/router.hpp"

namespace autopilot::mapping {

struct RoutingMap {
  OsmMap map;
  std::unique_ptr<RouteGraph> graph;
  std::optional<Router> router;
  std::optional<PlaceIndex> places;
};

// The map at `map_path` with the route profile (the site's [route]) and the default router, in
// the ENU frame at `origin`.
core::StatusOr<std::unique_ptr<RoutingMap>> LoadRoutingMap(const std::string& map_path,
                                                           const GeoOrigin& origin,
                                                           const RouteProfile& profile = {});

// "lat,lon" (range-checked) or a place's anchor.
core::StatusOr<std::pair<double, double>> ResolveGoal(const PlaceIndex& places,
                                                      const std::string& goal);

// The route's waypoints as map-frame points, repeats (within 1 mm) dropped.
std::vector<Eigen::Vector2d> RouteXy(const Route& route);

// A polyline's length, m.
double PolylineLength(const std::vector<Eigen::Vector2d>& line);
// The point and unit direction at arc length s along a polyline (clamped to its ends; the
// first point and +x for an empty or degenerate one).
void PointAtArc(const std::vector<Eigen::Vector2d>& line, double s, Eigen::Vector2d* p,
                Eigen::Vector2d* dir);

}  // namespace autopilot::mapping
