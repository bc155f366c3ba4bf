#pragma once
// The global router: snaps a geographic point onto the nearest routable edge (an R-tree of the
// edges' segments, projection onto the segment, not the nearest node), finds the cheapest route
// between two snapped points with A*, and densifies it into waypoints for the local planner.
// Edges the local planner reports impassable can be blocked and the route found again.
//
// Units and frames: WGS84 degrees; metres, seconds; waypoints in the ENU `map` frame of the
// graph's origin (x east, y north) and in lat/lon.
//
// Optimality: the A* heuristic is the great-circle distance to the goal on a sphere of radius
// a(1 - e^2) = 6335439 m, the smallest meridional radius of curvature of WGS84. Every line
// element on the ellipsoid is at least as long as its image on that sphere, so the great-circle
// distance never exceeds the geodesic length of any path, which never exceeds its cost (all cost
// factors are >= 1). The heuristic is a metric, hence consistent: each node is settled once and
// the route found is optimal (the same cost as Dijkstra's, which FindRoute also offers).
//
// Route ends: a route starts at the projection of the start point on its edge and ends at the
// projection of the goal, travelling the partial edges as if they were split there (one-way
// rules included); a snapped point at an edge end (fraction 0 or 1) is the node itself.
//
// Thread safety: the const functions may run concurrently; BlockEdge/UnblockEdge/ClearBlocked
// must not run concurrently with anything else. The RouteGraph must outlive the Router.
//
// Edges: a point farther than max_snap_distance_m from every usable edge fails to snap
// (NotFound). No route (different components, every path blocked, one-way rules) is NotFound
// whose message starts "no route:" and says which; `reason` tells it to code. Blocked edges are
// neither snapped to nor travelled.

#include <cstdint>
#include <memory>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/mapping/route_graph.hpp"

namespace autopilot::mapping {

// A point on an edge.
struct EdgePoint {
  std::int32_t edge = -1;
  double fraction = 0.0;  // along the edge from its `from` node, [0, 1]
  double x_m = 0.0;       // ENU map frame
  double y_m = 0.0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double distance_m = 0.0;  // from the query point to this point (0 for a node)
};

struct RouteWaypoint {
  double x_m = 0.0;  // ENU map frame
  double y_m = 0.0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
};

struct Route {
  EdgePoint from;
  EdgePoint to;
  double length_m = 0.0;                 // geodesic length, partial end edges included
  double cost = 0.0;                     // sum of length x cost factor; what the search minimises
  double duration_s = 0.0;               // at the profile's speeds
  std::vector<std::int64_t> osm_nodes;   // graph nodes passed, in order, an end at a node
                                         // included (none if both ends lie inside one edge)
  std::vector<std::int32_t> edges;       // edges travelled, partial end edges included
  std::vector<RouteWaypoint> waypoints;  // start, every <= waypoint_spacing_m, all corners, goal
  std::int32_t settled_nodes = 0;        // search effort
};

enum class NoRouteReason {
  kNone,
  kDifferentComponents,  // start and goal lie in different connected components
  kBlocked,              // blocked edges cut every path
  kOneway,               // connected, but one-way rules leave no path from start to goal
};

class Router {
 public:
  struct Options {
    double max_snap_distance_m = 100.0;      // (0, 1e6]
    double waypoint_spacing_m = 0.3;         // largest gap between waypoints, (0, 1000]
    bool snap_to_largest_component = false;  // ignore islands when snapping
    core::Status Validate() const;
  };
  enum class Search { kAStar, kDijkstra };

  static core::StatusOr<Router> Create(const RouteGraph& graph, const Options& options);
  Router(Router&&) noexcept;
  Router& operator=(Router&&) noexcept;
  ~Router();

  core::StatusOr<EdgePoint> Snap(double lat_deg, double lon_deg) const;
  core::StatusOr<EdgePoint> SnapXy(double x_m, double y_m) const;
  // The node itself as an edge point (to re-route from the node behind a blocked edge).
  core::StatusOr<EdgePoint> AtNode(std::int32_t node) const;

  core::StatusOr<Route> FindRoute(const EdgePoint& from, const EdgePoint& to,
                                  Search search = Search::kAStar,
                                  NoRouteReason* reason = nullptr) const;
  core::StatusOr<Route> FindRoute(double from_lat_deg, double from_lon_deg, double to_lat_deg,
                                  double to_lon_deg, NoRouteReason* reason = nullptr) const;

  core::Status BlockEdge(std::int32_t edge);
  core::Status BlockEdgeBetween(std::int64_t osm_a, std::int64_t osm_b);
  // Blocks the usable edge nearest to an ENU point (where the local planner found the way
  // impassable) and returns it; NotFound as for SnapXy.
  core::StatusOr<std::int32_t> BlockEdgeNearXy(double x_m, double y_m);
  core::Status UnblockEdge(std::int32_t edge);
  void ClearBlocked();
  bool IsBlocked(std::int32_t edge) const;
  int blocked_count() const;

  const RouteGraph& graph() const;
  // ENU <-> WGS84 in the graph's frame.
  void ToXy(double lat_deg, double lon_deg, double* x_m, double* y_m) const;
  void ToLatLon(double x_m, double y_m, double* lat_deg, double* lon_deg) const;

 private:
  struct Impl;
  explicit Router(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Great-circle distance on the sphere of radius 6335439 m: a lower bound of the WGS84 geodesic
// distance between the two points (see above).
double GeodesicLowerBoundM(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg);

}  // namespace autopilot::mapping
