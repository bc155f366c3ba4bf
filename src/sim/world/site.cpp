#include "autopilot/sim/site.hpp"

#include <filesystem>

#include "autopilot/core/config.hpp"

namespace autopilot::sim {

std::map<std::string, double> DefaultWayWidthsM() {
  return {{"residential", 6.0}, {"living_street", 5.0}, {"unclassified", 5.0}, {"service", 4.0},
          {"pedestrian", 4.0},  {"track", 3.0},         {"cycleway", 2.0},     {"footway", 2.0},
          {"path", 1.5},        {"bridleway", 1.5},     {"steps", 0.0}};
}

core::StatusOr<SiteConfig> LoadSite(const std::string& path) {
  auto file = core::ConfigFile::Load(path);
  if (!file.ok()) return file.status();
  core::ConfigReader reader(*file);
  SiteConfig site;
  std::string map_file = "campus.osm";
  reader.Read("site.name", &site.name);
  reader.Read("site.map_file", &map_file);
  if (!reader.Has("origin.lat_deg")) reader.AddError("origin.lat_deg", "is required");
  if (!reader.Has("origin.lon_deg")) reader.AddError("origin.lon_deg", "is required");
  reader.Read("origin.lat_deg", &site.origin.lat_deg, -90.0, 90.0);
  reader.Read("origin.lon_deg", &site.origin.lon_deg, -180.0, 180.0);
  reader.Read("origin.alt_m", &site.origin.alt_m, -500.0, 9000.0);
  for (auto& [type, width_m] : site.way_width_m) {
    reader.Read("way_width_m." + type, &width_m, 0.0, 30.0);
  }
  reader.Read("buildings.level_height_m", &site.building_level_height_m, 0.1, 10.0);
  reader.Read("buildings.default_height_m", &site.building_default_height_m, 0.1, 300.0);
  reader.Read("sim.parked_cars", &site.parked_cars, 0, 10000);
  reader.Read("sim.bins", &site.bins, 0, 10000);
  reader.Read("sim.kerbs", &site.kerbs, 0, 10000);
  reader.Read("sim.pedestrians", &site.pedestrians, 0, 10000);
  if (map_file.empty()) reader.AddError("site.map_file", "is empty");
  AUTOPILOT_RETURN_IF_ERROR(reader.Finish());
  const std::filesystem::path map(map_file);
  site.map_path =
      map.is_absolute() ? map.string() : (std::filesystem::path(path).parent_path() / map).string();
  return site;
}

}  // namespace autopilot::sim
