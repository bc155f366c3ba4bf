#include "site_matchers.hpp"

#include <string>
#include <utility>

#include "autopilot/mapping/building_outlines.hpp"
#include "autopilot/mapping/drivable_edges.hpp"
#include "autopilot/mapping/occupancy_grid.hpp"
#include "autopilot/mapping/osm_map.hpp"

namespace autopilot::estimation {
namespace {

// A lidar map's YAML (map_server's layout) as the map matcher reads it.
core::StatusOr<LidarWallMap> LidarWallMapOf(const std::string& yaml_path) {
  auto grid = mapping::OccupancyGrid::Read(yaml_path);
  if (!grid.ok()) return grid.status();
  return LidarWallMap{grid->origin(), grid->resolution_m(), grid->width(), grid->height(),
                      grid->CellClasses()};
}

}  // namespace

core::StatusOr<SiteMatchers> MakeSiteMatchers(const config::AppConfig& config,
                                              const sim::SiteConfig& site, bool walls,
                                              bool road_edges) {
  const std::string& source = config.estimation.map_source;
  const bool outlines = walls && source != "lidar-map";
  std::optional<mapping::OsmMap> map;
  const mapping::GeoOrigin origin{site.origin.lat_deg, site.origin.lon_deg, site.origin.alt_m};
  if (outlines || road_edges) {
    auto loaded = mapping::LoadOsmFile(site.map_path);
    if (!loaded.ok()) return loaded.status();
    map.emplace(std::move(loaded).value());
  }
  SiteMatchers out;
  if (walls) {
    mapping::BuildingOutlines rings;
    if (outlines) rings = mapping::ExtractBuildingOutlines(*map, origin);
    LidarWallMap lidar_map;
    if (source != "outlines") {
      auto read = LidarWallMapOf(config.estimation.lidar_map);
      if (!read.ok()) {
        return core::InvalidArgumentError(config.path + ": [estimation] lidar_map: " +
                                          read.status().message());
      }
      lidar_map = std::move(read).value();
    }
    if (!rings.rings.empty() || lidar_map.width > 0) {
      auto matcher = MapMatcher::Create(rings.rings, {}, {}, std::move(lidar_map));
      if (!matcher.ok()) return matcher.status();
      out.walls.emplace(std::move(matcher).value());
    }
  }
  if (road_edges) {
    const mapping::DrivableEdges edges =
        mapping::ExtractDrivableEdges(*map, origin, site.way_width_m);
    if (edges.rings.empty()) {
      return core::InvalidArgumentError(config.path + ": [camera] road_edges: the site map " +
                                        site.map_path + " has no drivable surface to match");
    }
    auto matcher =
        MapMatcher::Create(edges.rings, MapMatcher::RoadEdgeOptions(), edges.depth);
    if (!matcher.ok()) return matcher.status();
    out.road_edges.emplace(std::move(matcher).value());
  }
  return out;
}

}  // namespace autopilot::estimation
