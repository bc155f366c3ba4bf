#include "autopilot/sim/site.hpp"

#include <algorithm>
#include <filesystem>

#include "autopilot/core/config.hpp"

namespace autopilot::sim {

std::map<std::string, double> DefaultWayWidthsM() {
  return {// Roads: the carriageway between the kerbs.
          {"primary", 10.0},
          {"primary_link", 6.0},
          {"secondary", 9.0},
          {"secondary_link", 6.0},
          {"tertiary", 7.0},
          {"tertiary_link", 5.0},
          {"unclassified", 5.0},
          {"residential", 6.0},
          {"living_street", 5.0},
          {"service", 4.0},
          {"road", 5.0},
          {"busway", 4.0},
          // Paths.
          {"pedestrian", 4.0},
          {"track", 3.0},
          {"cycleway", 2.0},
          {"footway", 2.0},
          {"path", 1.5},
          {"bridleway", 1.5},
          {"corridor", 2.0},
          // Never drivable for the robot.
          {"motorway", 0.0},
          {"motorway_link", 0.0},
          {"trunk", 0.0},
          {"trunk_link", 0.0},
          {"steps", 0.0},
          {"construction", 0.0},
          {"proposed", 0.0},
          {"raceway", 0.0},
          {"bus_guideway", 0.0},
          {"elevator", 0.0}};
}

namespace {

// [route]: the site's route profile over mapping::RouteProfile's defaults.
void ReadRouteProfile(core::ConfigReader& reader, mapping::RouteProfile* p) {
  reader.Read("route.allow_private", &p->allow_private);
  reader.Read("route.access_keys", &p->access_keys);
  reader.Read("route.allowed_access", &p->allowed_access);
  reader.Read("route.impassable_barriers", &p->impassable_barriers);
  for (const std::string& type : reader.Children("route.highway")) {
    const std::string key = "route.highway." + type;
    auto rule = std::find_if(p->highways.begin(), p->highways.end(),
                             [&](const mapping::HighwayRule& r) { return r.highway == type; });
    const bool known = rule != p->highways.end();
    mapping::HighwayRule r = known ? *rule : mapping::HighwayRule{type, 1.5, 2.0, false};
    bool routable = true;
    reader.Read(key + ".speed_mps", &r.speed_mps, 0.1, 20.0);
    reader.Read(key + ".cost_factor", &r.cost_factor, 1.0, 1000.0);
    reader.Read(key + ".oneway", &r.respect_oneway);
    reader.Read(key + ".routable", &routable);
    if (known && routable) {
      *rule = r;
    } else if (known) {
      p->highways.erase(rule);
    } else if (routable) {
      p->highways.push_back(r);
    }
  }
  for (const std::string& surface : reader.Children("route.surface_cost_factor")) {
    double factor = 1.0;
    reader.Read("route.surface_cost_factor." + surface, &factor, 1.0, 1000.0);
    auto it = std::find_if(p->surface_cost_factor.begin(), p->surface_cost_factor.end(),
                           [&](const auto& e) { return e.first == surface; });
    if (it != p->surface_cost_factor.end()) {
      it->second = factor;
    } else {
      p->surface_cost_factor.emplace_back(surface, factor);
    }
  }
  if (const core::Status valid = p->Validate(); !valid.ok())
    reader.AddError("route", valid.message());
}

}  // namespace

std::string SiteSettingsPath(const std::string& folder_or_file) {
  std::error_code ec;
  return std::filesystem::is_directory(folder_or_file, ec)
             ? (std::filesystem::path(folder_or_file) / "site.toml").string()
             : folder_or_file;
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
  for (const std::string& type : reader.Children("way_width_m")) {
    double width_m = 0.0;
    reader.Read("way_width_m." + type, &width_m, 0.0, 30.0);
    site.way_width_m[type] = width_m;
  }
  ReadRouteProfile(reader, &site.route);
  reader.Read("buildings.level_height_m", &site.building_level_height_m, 0.1, 10.0);
  reader.Read("buildings.default_height_m", &site.building_default_height_m, 0.1, 300.0);
  reader.Read("sim.parked_cars", &site.parked_cars, 0, 10000);
  reader.Read("sim.bins", &site.bins, 0, 10000);
  reader.Read("sim.kerbs", &site.kerbs, 0, 10000);
  reader.Read("sim.pedestrians", &site.pedestrians, 0, 10000);
  reader.Read("sim.extent_m", &site.sim_extent_m, 0.0, 20000.0);
  if (map_file.empty()) reader.AddError("site.map_file", "is empty");
  AUTOPILOT_RETURN_IF_ERROR(reader.Finish());
  const std::filesystem::path map(map_file);
  site.map_path =
      map.is_absolute() ? map.string() : (std::filesystem::path(path).parent_path() / map).string();
  return site;
}

}  // namespace autopilot::sim
