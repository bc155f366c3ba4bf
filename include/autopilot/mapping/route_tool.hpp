#pragma once
// What `autopilot places` and `autopilot route` do, as functions of their arguments and two
// output streams, so the command file stays a thin shell and tests run them directly.
//
// `places`: every place of the map (name, label, OSM object, anchor), as text or one JSON
// object {"map", "count", "places": [{"name", "label", "osm", "lat", "lon", "entrance"}]}.
// `route`: A and B are "lat,lon" (degrees) or a place name; prints the route as text or one
// JSON object with at least length_m, waypoints ([[lat, lon], ...]), osm_nodes and query_us
// (snapping + search + densification, microseconds), and draws it to a PNG on request.
//
// Exit codes: 0 done; 1 the map, the origin or the PNG could not be used; 2 an unknown place
// (stderr lists close matches) or a malformed coordinate; 3 no route (stderr gives the reason:
// too far from any way, different components, blocked, one-way).
//
// Thread safety: none needed (start-up style, one call per process). Reads the map file and
// writes the PNG; reads a clock only to report query_us.

#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <utility>

#include "autopilot/core/status.hpp"
#include "autopilot/mapping/osm_map.hpp"
#include "autopilot/mapping/route_graph.hpp"
#include "autopilot/mapping/router.hpp"

namespace autopilot::mapping {

inline constexpr int kToolExitOk = 0;
inline constexpr int kToolExitError = 1;
inline constexpr int kToolExitUnknownPlace = 2;
inline constexpr int kToolExitNoRoute = 3;

struct RouteToolOptions {
  std::string map_path;
  std::optional<GeoOrigin> origin;  // ENU origin (the site's); absent: the map's centre
  RouteProfile profile;
  Router::Options router;
};

struct RouteRequest {
  std::string from;  // "lat,lon" or a place name
  std::string to;
  bool json = false;
  std::string png_path;  // empty: no picture
};

int RunPlacesTool(const RouteToolOptions& options, bool json, std::ostream& out, std::ostream& err);
int RunRouteTool(const RouteToolOptions& options, const RouteRequest& request, std::ostream& out,
                 std::ostream& err);

// "47.25,8.0" (white space allowed around the numbers) -> {lat, lon}; nullopt when the text is
// not two numbers separated by a comma. Range is not checked here.
std::optional<std::pair<double, double>> ParseLatLon(std::string_view text);

// Draws the map (buildings, every highway by type, routable edges brighter), the route and its
// two ends (named `from` and `to`) into a PNG of at most max_side_px pixels on the longer side,
// with a legend, a scale bar and a north arrow. `route` may be null.
core::Status DrawRoutePng(const OsmMap& map, const Router& router, const Route* route,
                          const std::string& path, int max_side_px = 1600,
                          const std::string& from = "A", const std::string& to = "B");

}  // namespace autopilot::mapping
