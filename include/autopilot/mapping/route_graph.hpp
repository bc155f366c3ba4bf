#pragma once
// The routable graph of an OSM map for a delivery-robot profile: which highway types the robot
// may use, at what speed and cost, which access tags let it through, which one-way rules bind it.
// Vertices are the OSM nodes of the routable ways; an edge joins two consecutive nodes of a way
// and may be one-way; connected components are labelled.
//
// Units and frames: lengths in metres (WGS84 geodesic, GeographicLib), speeds in m/s, positions
// in WGS84 degrees and in the ENU `map` frame (GeographicLib::LocalCartesian at `origin`, x east,
// y north) of the site. Edge cost = length_m x cost factor, and every cost factor is >= 1, so the
// router's great-circle lower bound never exceeds the cost of a path (see router.hpp).
//
// Thread safety: a built RouteGraph is immutable; any number of threads may read it.
//
// Edges of the profile: a way whose highway type is not in the profile, or whose access tags deny
// the robot, contributes nothing. A node with an impassable barrier or denying access tags cuts
// the ways through it. A way node missing from the file cuts the way there. Zero-length steps
// (the same node twice in a row) are skipped. Build fails (InvalidArgument) when the profile is
// invalid or no edge at all is routable, with the counts that explain why.

#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/mapping/osm_map.hpp"

namespace autopilot::mapping {

// Geographic origin of the ENU map frame (a site's `[origin]`).
struct GeoOrigin {
  double lat_deg = 0.0;  // [-90, 90]
  double lon_deg = 0.0;  // [-180, 180]
  double alt_m = 0.0;    // ellipsoidal height, m
};

// The centre of the map's node bounding box at height 0: the default when no site is given.
GeoOrigin CentreOf(const OsmMap& map);

struct HighwayRule {
  std::string highway;          // a highway=* value
  double speed_mps = 1.0;       // the robot's cruise speed on it, (0, 20]
  double cost_factor = 1.0;     // cost per metre of length, [1, 1000]; > 1 makes it less preferred
  bool respect_oneway = false;  // oneway=* and junction=roundabout bind the robot (roads, where it
                                // drives with the traffic); on the others only oneway:foot does
};

struct RouteProfile {
  // The highway types the robot may use. Absent types (steps, motorways, trunk, primary...) are
  // excluded. Defaults: a 1:10 delivery car that prefers paths over roads.
  std::vector<HighwayRule> highways = {
      {"footway", 1.2, 1.0, false},      {"pedestrian", 1.2, 1.0, false},
      {"path", 1.0, 1.2, false},         {"cycleway", 1.2, 1.1, false},
      {"living_street", 1.2, 1.1, true}, {"service", 1.5, 1.2, true},
      {"residential", 1.5, 1.4, true},   {"unclassified", 1.5, 1.6, true},
      {"track", 1.0, 1.5, false},
  };
  // Access keys, most specific first: the first one a way or node has decides.
  std::vector<std::string> access_keys = {"foot", "access"};
  // Values that let the robot through; every other value (no, use_sidepath, agricultural, ...)
  // denies it. `private` is governed by allow_private.
  std::vector<std::string> allowed_access = {"yes",      "designated", "permissive", "destination",
                                             "delivery", "customers",  "official"};
  bool allow_private = true;  // a campus robot may use the campus's own private roads
  // barrier=* values on a node that the robot cannot pass whatever the access tags say.
  std::vector<std::string> impassable_barriers = {
      "wall",  "fence",         "hedge",       "turnstile", "full-height_turnstile",
      "stile", "cycle_barrier", "kissing_gate"};
  // Extra cost factor by surface=* (multiplies the type's factor), each >= 1.
  std::vector<std::pair<std::string, double>> surface_cost_factor = {
      {"gravel", 1.3}, {"fine_gravel", 1.2}, {"unpaved", 1.5}, {"dirt", 1.6},
      {"ground", 1.6}, {"grass", 2.5},       {"sand", 3.0},    {"mud", 4.0}};

  core::Status Validate() const;
};

struct GraphNode {
  std::int64_t osm_id = 0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double x_m = 0.0;  // ENU map frame
  double y_m = 0.0;
  std::int32_t component = -1;  // 0 = the largest component
};

struct GraphEdge {
  std::int32_t from = -1;  // node indices, in the way's drawing direction
  std::int32_t to = -1;
  std::int64_t way_id = 0;
  std::int32_t rule = -1;  // index into RouteProfile::highways
  double length_m = 0.0;   // geodesic length
  double cost = 0.0;       // length_m x cost factor (type x surface)
  double speed_mps = 0.0;
  bool forward = true;   // from -> to allowed
  bool backward = true;  // to -> from allowed
};

// One direction of an edge that the robot may travel, out of a node.
struct GraphArc {
  std::int32_t to = -1;
  std::int32_t edge = -1;
};

struct GraphStats {
  int highway_ways = 0;          // ways with a highway=* tag
  int routable_ways = 0;         // of those, ways that gave at least one edge
  int excluded_type_ways = 0;    // highway type not in the profile
  int excluded_access_ways = 0;  // access tags deny the robot
  int impassable_nodes = 0;      // barriers and nodes whose access denies the robot
  int skipped_missing_refs = 0;  // steps dropped because a node is not in the file
  int oneway_edges = 0;          // edges with one direction only
};

class RouteGraph {
 public:
  static core::StatusOr<RouteGraph> Build(const OsmMap& map, const RouteProfile& profile,
                                          const GeoOrigin& origin);

  const std::vector<GraphNode>& nodes() const { return nodes_; }
  const std::vector<GraphEdge>& edges() const { return edges_; }
  std::span<const GraphArc> OutArcs(std::int32_t node) const;
  const RouteProfile& profile() const { return profile_; }
  const GeoOrigin& origin() const { return origin_; }
  const GraphStats& stats() const { return stats_; }
  // Node counts per component, largest first (index = GraphNode::component).
  const std::vector<std::int32_t>& component_sizes() const { return component_sizes_; }

  // Graph node of an OSM node id, -1 when the node is not on a routable way.
  std::int32_t NodeOfOsmId(std::int64_t osm_id) const;
  // The cheapest edge joining two OSM nodes (either direction), -1 when there is none.
  std::int32_t EdgeBetween(std::int64_t osm_a, std::int64_t osm_b) const;

 private:
  std::vector<GraphNode> nodes_;
  std::vector<GraphEdge> edges_;
  std::vector<std::int32_t> arc_begin_;  // CSR: arcs_[arc_begin_[n], arc_begin_[n + 1])
  std::vector<GraphArc> arcs_;
  std::vector<std::int32_t> component_sizes_;
  std::vector<std::pair<std::int64_t, std::int32_t>> osm_to_node_;  // sorted by osm id
  RouteProfile profile_;
  GeoOrigin origin_;
  GraphStats stats_;
};

}  // namespace autopilot::mapping
