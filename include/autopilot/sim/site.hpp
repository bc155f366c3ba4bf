#pragma once
// The settings of one site in maps/<site>/site.toml: where its OSM map is, the geographic origin
// of its ENU `map` frame, the drivable width per highway type and the simulator's defaults.
//
// Units: degrees (WGS84), metres. Thread safety: LoadSite is start-up code (file I/O); the
// struct is a plain value.
//
// Edges: the file is read strictly (core::ConfigReader): an unknown or misspelt key, a value of
// the wrong type or out of range is an error naming the key, the file and the line. Absent keys
// keep the defaults below. A highway type the table does not name is not drivable.

#include <map>
#include <string>

#include "autopilot/core/status.hpp"

namespace autopilot::sim {

struct GeoOrigin {
  double lat_deg = 0.0;  // [-90, 90]
  double lon_deg = 0.0;  // [-180, 180]
  double alt_m = 0.0;    // ellipsoidal height, [-500, 9000]
};

// The highway=* values whose width site.toml may set, with their defaults, m.
std::map<std::string, double> DefaultWayWidthsM();

struct SiteConfig {
  std::string name;      // site.name
  std::string map_path;  // site.map_file resolved against the folder of site.toml
  GeoOrigin origin;
  std::map<std::string, double> way_width_m = DefaultWayWidthsM();  // [0, 30] each
  double building_level_height_m = 3.0;                             // (0, 10]
  double building_default_height_m = 6.0;                           // (0, 300]
  int parked_cars = 20;                                             // [0, 10000]
  int bins = 30;                                                    // [0, 10000]
  int kerbs = 20;                                                   // [0, 10000]
  int pedestrians = 10;                                             // [0, 10000]
};

// Reads maps/<site>/site.toml. NotFound when the file is missing; InvalidArgument with every
// bad key otherwise. `origin.lat_deg` and `origin.lon_deg` are required.
core::StatusOr<SiteConfig> LoadSite(const std::string& path);

}  // namespace autopilot::sim
