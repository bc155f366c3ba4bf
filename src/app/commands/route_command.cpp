// `autopilot places` and `autopilot route`: the map's named destinations, and a route between
// two of them (or lat,lon points) as text, JSON and a PNG. The work is in mapping_route_tool.

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "autopilot/mapping/route_tool.hpp"
#include "autopilot/sim/site.hpp"
#include "commands.hpp"
#include "data_paths.hpp"

namespace autopilot::app {
namespace {

struct MapArgs {
  std::string map = DataPath("maps/campus/campus.osm");
  bool map_given = false;                 // --map on the command line (else a --site's own map)
  std::string site;                       // empty: site.toml beside the map, when it names this map
  std::vector<std::string> add_highways;  // extra highway types (their pavements)
};

void AddMapOptions(CLI::App* cmd, MapArgs* args, bool routing) {
  cmd->add_option("--map", args->map,
                  "OSM file (XML, .osm.gz/.bz2, PBF); default: --site's map, "
                  "else the bundled campus")
      ->capture_default_str()
      ->each([args](const std::string&) { args->map_given = true; });
  if (routing) {
    cmd->add_option("--add-highway", args->add_highways,
                    "Also use these highway types (e.g. tertiary,secondary: their pavements), at "
                    "1.5 m/s and cost factor 2")
        ->delimiter(',');
  }
  cmd->add_option("--site", args->site,
                  "A site folder or its site.toml: its map, its [origin] for the ENU frame and "
                  "its [route] profile (default: the site.toml beside the map, else the map's "
                  "centre and the default profile)");
}

// Options for the tool: the site's origin and route profile (when the site is this map's), then
// the extra highway types; exit code 1 and a message when the site file or profile is unusable.
int ToolOptions(const MapArgs& args, mapping::RouteToolOptions* out) {
  out->map_path = args.map;
  const auto with_extra_highways = [&] {
    // Types the profile does not route already.
    for (const std::string& type : args.add_highways) {
      const auto& h = out->profile.highways;
      if (std::none_of(h.begin(), h.end(), [&](const auto& r) { return r.highway == type; }))
        out->profile.highways.push_back({type, 1.5, 2.0, false});
    }
    if (const core::Status valid = out->profile.Validate(); !valid.ok()) {
      std::cerr << "route: " << valid.message() << "\n";
      return mapping::kToolExitError;
    }
    return 0;
  };
  std::string site = args.site.empty() ? "" : sim::SiteSettingsPath(args.site);
  if (site.empty()) {
    const auto beside = std::filesystem::path(args.map).parent_path() / "site.toml";
    std::error_code ec;
    if (!std::filesystem::exists(beside, ec)) return with_extra_highways();
    site = beside.string();
  }
  auto loaded = sim::LoadSite(site);
  if (!loaded.ok()) {
    std::cerr << "route: " << loaded.status().ToString() << "\n";
    return mapping::kToolExitError;
  }
  if (!args.site.empty() && !args.map_given) out->map_path = loaded->map_path;
  std::error_code ec;
  const bool same_map = std::filesystem::equivalent(loaded->map_path, out->map_path, ec);
  if (!same_map && args.site.empty()) return with_extra_highways();  // another map's site file
  out->origin =
      mapping::GeoOrigin{loaded->origin.lat_deg, loaded->origin.lon_deg, loaded->origin.alt_m};
  out->profile = loaded->route;
  return with_extra_highways();
}

}  // namespace

void AddRouteCommands(const CommandContext& ctx) {
  struct PlacesArgs {
    MapArgs map;
    bool json = false;
  };
  auto pa = std::make_shared<PlacesArgs>();
  CLI::App* places = ctx.app->add_subcommand("places", "List the named destinations of a map");
  AddMapOptions(places, &pa->map, false);
  places->add_flag("--json", pa->json, "One JSON object on stdout");
  OnRun(places, ctx, [pa] {
    mapping::RouteToolOptions options;
    if (const int rc = ToolOptions(pa->map, &options); rc != 0) return rc;
    return mapping::RunPlacesTool(options, pa->json, std::cout, std::cerr);
  });

  struct RouteArgs {
    MapArgs map;
    mapping::RouteRequest request;
  };
  auto ra = std::make_shared<RouteArgs>();
  CLI::App* route = ctx.app->add_subcommand(
      "route",
      "Plan the optimal route between two places or lat,lon points (exit 2: unknown place, "
      "3: no route)");
  AddMapOptions(route, &ra->map, true);
  route->add_option("--from", ra->request.from, "Start: \"lat,lon\" or a place name")->required();
  route->add_option("--to", ra->request.to, "Goal: \"lat,lon\" or a place name")->required();
  route->add_flag("--json", ra->request.json,
                  "One JSON object on stdout (length_m, waypoints, osm_nodes, query_us, ...)");
  route->add_option("--png", ra->request.png_path, "Draw the map and the route into this PNG");
  OnRun(route, ctx, [ra] {
    mapping::RouteToolOptions options;
    if (const int rc = ToolOptions(ra->map, &options); rc != 0) return rc;
    return mapping::RunRouteTool(options, ra->request, std::cout, std::cerr);
  });
}

}  // namespace autopilot::app
