#include "autopilot/sim/site_init.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <unordered_set>

#include "autopilot/core/format.hpp"
#include "autopilot/mapping/osm_map.hpp"
#include "autopilot/mapping/places.hpp"
#include "autopilot/mapping/router.hpp"

namespace autopilot::sim {
namespace {

// The bigger roads site init adds to the default profile: routable, but dearer than the paths
// and the campus's own service roads; the robot drives with the traffic on them.
struct AddedRoad {
  const char* type;
  double cost_factor;
};
constexpr AddedRoad kAddedRoads[] = {
    {"tertiary", 2.0},       {"tertiary_link", 2.0}, {"road", 2.0},         {"secondary", 2.5},
    {"secondary_link", 2.5}, {"primary", 3.0},       {"primary_link", 3.0},
};


std::string SiteToml(const std::string& name, const std::string& map_file, const GeoOrigin& origin,
                     bool origin_given, const std::set<std::string>& types) {
  std::ostringstream t;
  t << "# Site settings of " << name << ", written by `autopilot site init` from " << map_file
    << ".\n# Read strictly by sim::LoadSite; edit freely (docs/navigation.md, \"The site's route"
       " profile\").\n\n";
  t << "[site]\nname = \"" << name << "\"\nmap_file = \"" << map_file << "\"\n\n";
  t << "# Geographic origin of the local ENU `map` frame (WGS84): "
    << (origin_given ? "as given" : "the median of the map's highway nodes") << ".\n";
  t << "[origin]\nlat_deg = " << core::FormatFixed(origin.lat_deg, 7)
    << "\nlon_deg = " << core::FormatFixed(origin.lon_deg, 7) << "\nalt_m = " << core::FormatFixed(origin.alt_m, 1)
    << "\n\n";
  t << "# Width of the drivable surface of each highway=* type this map has, m (0 = not "
       "drivable).\n[way_width_m]\n";
  const std::map<std::string, double> widths = DefaultWayWidthsM();
  for (const std::string& type : types) {
    if (const auto w = widths.find(type); w != widths.end())
      t << type << " = " << core::FormatFixed(w->second, 1) << "\n";
  }
  t << "\n# The route profile: the defaults (paths, footways, service and residential roads) and"
       " the\n# bigger roads of this map at a higher cost, so the robot prefers the paths.\n";
  // What ProfileForHighways adds to the defaults, as the reader takes it back.
  const mapping::RouteProfile defaults;
  const mapping::RouteProfile profile = ProfileForHighways(types);
  bool any = false;
  for (std::size_t i = defaults.highways.size(); i < profile.highways.size(); ++i) {
    const mapping::HighwayRule& r = profile.highways[i];
    any = true;
    t << "[route.highway." << r.highway << "]\nspeed_mps = " << core::FormatFixed(r.speed_mps, 1)
      << "\ncost_factor = " << core::FormatFixed(r.cost_factor, 1)
      << "\noneway = " << (r.respect_oneway ? "true" : "false") << "\n";
  }
  if (!any) t << "# (none here: the default profile)\n";
  t << "\n[buildings]\nlevel_height_m = 3.0\ndefault_height_m = 6.0\n\n";
  t << "# Simulator defaults; `autopilot sim --seed` decides where they go.\n";
  t << "[sim]\nparked_cars = 20\nbins = 30\nkerbs = 20\npedestrians = 10\n";
  return t.str();
}

// The median position of the nodes of the map's highways (of all its nodes when it has none):
// the campus's middle, whatever far-away nodes a relation drags into an export.
GeoOrigin MedianOfWays(const mapping::OsmMap& map) {
  std::unordered_set<std::int64_t> ids;
  for (const mapping::OsmWay& w : map.ways) {
    if (mapping::FindTag(w.tags, "highway") != nullptr)
      ids.insert(w.node_ids.begin(), w.node_ids.end());
  }
  std::vector<double> lat, lon;
  for (const mapping::OsmNode& n : map.nodes) {
    if (!ids.empty() && ids.count(n.id) == 0) continue;
    lat.push_back(n.lat_deg);
    lon.push_back(n.lon_deg);
  }
  const auto median = [](std::vector<double>& v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  return {median(lat), median(lon), 0.0};
}

}  // namespace

mapping::RouteProfile ProfileForHighways(const std::set<std::string>& types) {
  mapping::RouteProfile p;
  for (const AddedRoad& r : kAddedRoads) {
    if (types.count(r.type) != 0) p.highways.push_back({r.type, 1.5, r.cost_factor, true});
  }
  return p;
}

core::StatusOr<SiteInitReport> InitSite(const SiteInitOptions& options) {
  namespace fs = std::filesystem;
  auto map = mapping::LoadOsmFile(options.map_path);
  if (!map.ok()) return map.status();
  if (map->nodes.empty()) return core::InvalidArgumentError(options.map_path + ": no nodes");
  SiteInitReport report;
  const fs::path out(options.out_dir);
  report.site_path = (out / "site.toml").string();
  std::error_code ec;
  if (fs::exists(report.site_path, ec)) {
    return core::AlreadyExistsError(report.site_path +
                                    " exists; remove it or choose another --out");
  }
  fs::create_directories(out, ec);
  if (ec) return core::UnavailableError("cannot create " + out.string() + ": " + ec.message());
  const fs::path map_file = fs::path(options.map_path).filename();
  report.map_path = (out / map_file).string();
  if (!fs::exists(report.map_path, ec) || !fs::equivalent(report.map_path, options.map_path, ec)) {
    fs::copy_file(options.map_path, report.map_path, fs::copy_options::overwrite_existing, ec);
    if (ec) return core::UnavailableError("cannot copy the map to " + report.map_path);
  }

  // The highway types of the map's ways, with their counts.
  std::map<std::string, int> counts;
  for (const mapping::OsmWay& w : map->ways) {
    if (const std::string* h = mapping::FindTag(w.tags, "highway")) ++counts[*h];
    if (mapping::FindTag(w.tags, "building") != nullptr) ++report.building_outlines;
  }
  std::set<std::string> types;
  for (const auto& [type, n] : counts) types.insert(type);

  report.origin = options.origin.value_or(MedianOfWays(*map));
  const std::string name =
      options.name.empty() ? fs::path(options.map_path).stem().string() : options.name;
  {
    std::ofstream f(report.site_path);
    f << SiteToml(name, map_file.string(), report.origin, options.origin.has_value(), types);
    if (!f) return core::UnavailableError("cannot write " + report.site_path);
  }
  // What was written, read back as every user of the site reads it.
  auto site = LoadSite(report.site_path);
  if (!site.ok()) return site.status();
  for (const auto& [type, n] : counts) {
    const bool routable =
        std::any_of(site->route.highways.begin(), site->route.highways.end(),
                    [&](const mapping::HighwayRule& r) { return r.highway == type; });
    report.highways.push_back({type, n, routable});
  }
  std::stable_sort(report.highways.begin(), report.highways.end(),
                   [](const HighwayCount& a, const HighwayCount& b) { return a.ways > b.ways; });

  const mapping::GeoOrigin origin{site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m};
  auto graph = mapping::RouteGraph::Build(*map, site->route, origin);
  if (!graph.ok()) {
    report.warnings.push_back("nothing is routable: " + graph.status().message());
    return report;
  }
  std::map<int, int> sizes;
  for (const mapping::GraphNode& n : graph->nodes()) ++sizes[n.component];
  for (const auto& [c, n] : sizes) report.component_nodes.push_back(n);
  std::sort(report.component_nodes.rbegin(), report.component_nodes.rend());
  auto router = mapping::Router::Create(*graph, {});
  if (!router.ok()) return router.status();
  auto places = mapping::PlaceIndex::Build(*map, {});
  if (!places.ok()) return places.status();
  std::set<std::string> seen;
  for (const mapping::Place& p : places->places()) {
    if (p.name.empty() || !seen.insert(p.name).second) continue;
    ++report.named_places;
    const auto at = router->Snap(p.lat_deg, p.lon_deg);
    const bool on_largest =
        at.ok() && graph->nodes()[static_cast<std::size_t>(
                                      graph->edges()[static_cast<std::size_t>(at->edge)].from)]
                           .component == 0;
    if (on_largest) {
      ++report.places_on_largest;
    } else {
      report.unreachable_places.push_back(p.name);
    }
  }
  if (!report.unreachable_places.empty()) {
    report.warnings.push_back(std::to_string(report.unreachable_places.size()) + " of " +
                              std::to_string(report.named_places) +
                              " named places are not reachable from the largest component "
                              "(more than 100 m from it, or on an island)");
  }
  if (report.component_nodes.size() > 1) {
    report.warnings.push_back(std::to_string(report.component_nodes.size()) +
                              " connected components: routes run only within one (the largest "
                              "has " +
                              std::to_string(report.component_nodes.front()) + " of " +
                              std::to_string(graph->nodes().size()) + " nodes)");
  }
  if (report.building_outlines == 0)
    report.warnings.push_back("no building outlines: map matching has nothing to match");
  if (report.named_places < 2)
    report.warnings.push_back("fewer than two named places: give goals as lat,lon");
  return report;
}

std::string FormatSiteReport(const SiteInitReport& r) {
  std::ostringstream o;
  o << "site " << r.site_path << " (map " << r.map_path << ")\n";
  o << "origin " << core::FormatFixed(r.origin.lat_deg, 7) << "," << core::FormatFixed(r.origin.lon_deg, 7) << "\n";
  o << "highway types (ways, routable):\n";
  for (const HighwayCount& h : r.highways) {
    char line[128];
    std::snprintf(line, sizeof(line), "  %-18s %6d  %s\n", h.type.c_str(), h.ways,
                  h.routable ? "routable" : "excluded");
    o << line;
  }
  o << "components: " << r.component_nodes.size();
  for (std::size_t i = 0; i < r.component_nodes.size() && i < 5; ++i)
    o << (i == 0 ? " (nodes: " : ", ") << r.component_nodes[i];
  o << (r.component_nodes.size() > 5 ? ", ...)" : r.component_nodes.empty() ? "" : ")") << "\n";
  o << "building outlines: " << r.building_outlines << "\n";
  o << "named places: " << r.named_places << ", " << r.places_on_largest
    << " on the largest component\n";
  for (const std::string& w : r.warnings) o << "warning: " << w << "\n";
  return o.str();
}

}  // namespace autopilot::sim
