#pragma once
// `autopilot site init`: a site folder from a campus's OSM file. It copies the map beside a
// site.toml with the ENU origin (the median of the map's highway nodes unless given), the drivable
// widths of the highway types the map has, and a route profile for them: the default profile
// (paths, footways, service and residential-class roads) plus the bigger roads the map has
// (primary, secondary, tertiary and their links, road) at a higher cost, so the robot prefers
// paths; motorways, trunks, steps, construction and the like stay excluded. It then routes over
// what it wrote and reports what a user must know: each highway type with its count and whether it
// is routable, the connected components, how many named places lie on the largest one.
// Thread-safety: start-up code (file I/O).

#include <optional>
#include <set>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/mapping/route_graph.hpp"
#include "autopilot/sim/site.hpp"

namespace autopilot::sim {

struct SiteInitOptions {
  std::string map_path;
  std::string out_dir;              // created if absent; an existing site.toml there is an error
  std::string name;                 // "" = the map file's name without its extension
  std::optional<GeoOrigin> origin;  // absent: the median of the map's highway nodes
};

struct HighwayCount {
  std::string type;
  int ways = 0;
  bool routable = false;
};

struct SiteInitReport {
  std::string site_path;  // <out_dir>/site.toml
  std::string map_path;   // the copy in out_dir
  GeoOrigin origin;
  std::vector<HighwayCount> highways;  // most ways first
  std::vector<int> component_nodes;    // graph nodes per connected component, largest first
  int building_outlines = 0;
  int named_places = 0;
  int places_on_largest = 0;  // named places that snap to the largest component
  std::vector<std::string> unreachable_places;
  std::vector<std::string> warnings;  // what the user must act on
};

// The route profile site init writes for a map with these highway types.
mapping::RouteProfile ProfileForHighways(const std::set<std::string>& types);

core::StatusOr<SiteInitReport> InitSite(const SiteInitOptions& options);

// The report as the command prints it.
std::string FormatSiteReport(const SiteInitReport& report);

}  // namespace autopilot::sim
