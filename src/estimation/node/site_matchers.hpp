#pragma once
// The estimation graph's two map matchers, built once at start from the site: the scan against
// the walls (estimation.map_source: the OSM building outlines, a lidar map of the site, or the
// lidar map where it has seen and the outlines beyond) and the camera's road edges against the
// drivable-surface outline. The OSM map is read once, and only when a matcher needs it.
// Errors name the config file and the key.

#include <optional>

#include "autopilot/config/app_config.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/estimation/map_matcher.hpp"
#include "autopilot/sim/site.hpp"

namespace autopilot::estimation {

struct SiteMatchers {
  std::optional<MapMatcher> walls;       // empty: not asked for, or the site has no walls
  std::optional<MapMatcher> road_edges;  // empty: not asked for
};

// `walls`, `road_edges`: which to build.
core::StatusOr<SiteMatchers> MakeSiteMatchers(const config::AppConfig& config,
                                              const sim::SiteConfig& site, bool walls,
                                              bool road_edges);

}  // namespace autopilot::estimation
