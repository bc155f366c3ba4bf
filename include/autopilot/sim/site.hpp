#pragma once
// The settings of one site in maps/<site>/site.toml: where its OSM map is, the geographic origin
// of its ENU `map` frame, the drivable width per highway type, the route profile (which ways the
// robot may use, at what cost) and the simulator's defaults.
//
// Units: degrees (WGS84), metres. Thread safety: LoadSite is start-up code (file I/O); the
// struct is a plain value.
//
// Edges: the file is read strictly (core::ConfigReader): an unknown or misspelt key, a value of
// the wrong type or out of range is an error naming the key, the file and the line. Absent keys
// keep the defaults below. A highway type the width table does not name is not drivable.
//
// [route] (all optional; absent: mapping::RouteProfile's defaults):
//   allow_private, access_keys, allowed_access, impassable_barriers  as in RouteProfile
//   [route.highway.<type>] speed_mps (0.1-20), cost_factor (1-1000), oneway (bool: oneway=* binds
//     the robot), routable (bool, default true; false excludes the type). A type the defaults do
//     not have starts at 1.5 m/s, cost factor 2, oneway not binding.
//   [route.surface_cost_factor] <surface> = factor (1-1000), beside the defaults.

#include <map>
#include <string>

#include "autopilot/core/status.hpp"
#include "autopilot/mapping/route_graph.hpp"

namespace autopilot::sim {

struct GeoOrigin {
  double lat_deg = 0.0;  // [-90, 90]
  double lon_deg = 0.0;  // [-180, 180]
  double alt_m = 0.0;    // ellipsoidal height, [-500, 9000]
};

// The drivable width of each highway=* value, m, as site.toml's [way_width_m] starts from (it may
// set any other value too). 0 = not drivable for the robot.
std::map<std::string, double> DefaultWayWidthsM();

struct SiteConfig {
  std::string name;      // site.name
  std::string map_path;  // site.map_file resolved against the folder of site.toml
  GeoOrigin origin;
  std::map<std::string, double> way_width_m = DefaultWayWidthsM();  // [0, 30] each
  mapping::RouteProfile route;                                      // [route]
  double building_level_height_m = 3.0;                             // (0, 10]
  double building_default_height_m = 6.0;                           // (0, 300]
  int parked_cars = 20;                                             // [0, 10000]
  int bins = 30;                                                    // [0, 10000]
  int kerbs = 20;                                                   // [0, 10000]
  int pedestrians = 10;                                             // [0, 10000]
  // The simulated world: the square of +-this around the origin, m; 0 = the whole map.
  double sim_extent_m = 2000.0;  // [0, 20000]
};

// A site given as its folder (what `autopilot site init` writes) or as its site.toml: the file.
std::string SiteSettingsPath(const std::string& folder_or_file);

// Reads maps/<site>/site.toml. NotFound when the file is missing; InvalidArgument with every
// bad key otherwise. `origin.lat_deg` and `origin.lon_deg` are required.
core::StatusOr<SiteConfig> LoadSite(const std::string& path);

}  // namespace autopilot::sim
