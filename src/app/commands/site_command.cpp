// `autopilot site init --map FILE.osm --out DIR [--name N] [--origin lat,lon]`: a site folder
// (site.toml and the map) from a campus's OSM file, and what a user must know about it.

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "autopilot/mapping/route_tool.hpp"
#include "autopilot/sim/site_init.hpp"
#include "commands.hpp"

namespace autopilot::app {
namespace {

struct SiteInitArgs {
  sim::SiteInitOptions options;
  std::string origin;  // "lat,lon"
};

int RunSiteInit(SiteInitArgs args) {
  if (!args.origin.empty()) {
    const auto ll = mapping::ParseLatLon(args.origin);
    if (!ll || std::abs(ll->first) > 90.0 || std::abs(ll->second) > 180.0) {
      std::fprintf(stderr, "autopilot: site init: --origin '%s' is not lat,lon\n",
                   args.origin.c_str());
      return 2;
    }
    args.options.origin = sim::GeoOrigin{ll->first, ll->second, 0.0};
  }
  auto report = sim::InitSite(args.options);
  if (!report.ok()) {
    std::fprintf(stderr, "autopilot: site init: %s\n", report.status().ToString().c_str());
    return 1;
  }
  std::printf("%s", sim::FormatSiteReport(*report).c_str());
  std::printf("next: autopilot route --site %s --from A --to B\n", args.options.out_dir.c_str());
  return 0;
}

}  // namespace

void AddSiteCommands(const CommandContext& ctx) {
  CLI::App* site = ctx.app->add_subcommand("site", "Bring up a site from its OSM map");
  site->require_subcommand(1);
  auto args = std::make_shared<SiteInitArgs>();
  CLI::App* init = site->add_subcommand(
      "init",
      "Write a site folder (site.toml and the map): ENU origin, way widths and a route profile "
      "for the highway types the map has; print each type, the components and the places");
  init->add_option("--map", args->options.map_path,
                   "The campus's OSM file (XML, .osm.gz/.bz2, PBF)")
      ->required()
      ->check(CLI::ExistingFile);
  init->add_option("--out", args->options.out_dir, "The site folder to write")->required();
  init->add_option("--name", args->options.name, "The site's name (default: the map's file name)");
  init->add_option("--origin", args->origin,
                   "The ENU origin as lat,lon (default: the median of the map's highway nodes)");
  OnRun(init, ctx, [args] { return RunSiteInit(*args); });
}

}  // namespace autopilot::app
