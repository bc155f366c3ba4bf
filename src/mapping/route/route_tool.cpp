// `autopilot places` and `autopilot route`: load, resolve, route, print (text or JSON).

#include "autopilot/mapping/route_tool.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "autopilot/mapping/places.hpp"

namespace autopilot::mapping {
namespace {

std::string JsonString(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string Num(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

std::string OsmRef(OsmType type, std::int64_t id) {
  return std::string(OsmTypeName(type)) + "/" + std::to_string(id);
}

// One end of a route as the user named it.
struct Endpoint {
  std::string query;
  const Place* place = nullptr;  // null for a coordinate
  double lat_deg = 0.0;
  double lon_deg = 0.0;
};

// Exit code and message when the text is neither a coordinate nor a known place.
int Resolve(const PlaceIndex& places, const std::string& text, const char* which, Endpoint* e,
            std::ostream& err) {
  e->query = text;
  if (const auto ll = ParseLatLon(text)) {
    if (!(std::abs(ll->first) <= 90.0 && std::abs(ll->second) <= 180.0)) {
      err << "route: " << which << " '" << text << "': latitude must be in [-90, 90] and "
          << "longitude in [-180, 180]\n";
      return kToolExitUnknownPlace;
    }
    e->lat_deg = ll->first;
    e->lon_deg = ll->second;
    return kToolExitOk;
  }
  auto p = places.Resolve(text);
  if (!p.ok()) {
    err << "route: " << which << ": " << p.status().message() << "\n";
    return kToolExitUnknownPlace;
  }
  e->place = *p;
  e->lat_deg = (*p)->lat_deg;
  e->lon_deg = (*p)->lon_deg;
  return kToolExitOk;
}

std::string EndpointJson(const Endpoint& e, const EdgePoint& snap) {
  std::string s = "{\"query\":" + JsonString(e.query);
  if (e.place != nullptr) {
    s += ",\"place\":" + JsonString(e.place->name) +
         ",\"osm\":" + JsonString(OsmRef(e.place->osm_type, e.place->osm_id));
  }
  s += ",\"lat\":" + Num(e.lat_deg, 7) + ",\"lon\":" + Num(e.lon_deg, 7) + ",\"snapped\":[" +
       Num(snap.lat_deg, 7) + "," + Num(snap.lon_deg, 7) +
       "],\"snap_distance_m\":" + Num(snap.distance_m, 3) + "}";
  return s;
}

struct Loaded {
  OsmMap map;
  GeoOrigin origin;
};

core::StatusOr<Loaded> Load(const RouteToolOptions& options) {
  auto map = LoadOsmFile(options.map_path);
  if (!map.ok()) return map.status();
  Loaded l{std::move(*map), {}};
  l.origin = options.origin ? *options.origin : CentreOf(l.map);
  return l;
}

}  // namespace

std::optional<std::pair<double, double>> ParseLatLon(std::string_view text) {
  const std::size_t comma = text.find(',');
  if (comma == std::string_view::npos || text.find(',', comma + 1) != std::string_view::npos) {
    return std::nullopt;
  }
  auto number = [](std::string_view part) -> std::optional<double> {
    const std::string s(part);
    const char* begin = s.c_str();
    char* end = nullptr;
    const double v = std::strtod(begin, &end);
    if (end == begin) return std::nullopt;
    while (*end == ' ' || *end == '\t') ++end;
    if (*end != '\0' || !std::isfinite(v)) return std::nullopt;
    return v;
  };
  const auto lat = number(text.substr(0, comma));
  const auto lon = number(text.substr(comma + 1));
  if (!lat || !lon) return std::nullopt;
  return std::pair<double, double>{*lat, *lon};
}

int RunPlacesTool(const RouteToolOptions& options, bool json, std::ostream& out,
                  std::ostream& err) {
  auto loaded = Load(options);
  if (!loaded.ok()) {
    err << "places: " << loaded.status().message() << "\n";
    return kToolExitError;
  }
  auto index = PlaceIndex::Build(loaded->map, {});
  if (!index.ok()) {
    err << "places: " << index.status().message() << "\n";
    return kToolExitError;
  }
  const auto& places = index->places();
  if (json) {
    out << "{\"map\":" << JsonString(options.map_path) << ",\"count\":" << places.size()
        << ",\"places\":[";
    for (std::size_t i = 0; i < places.size(); ++i) {
      const Place& p = places[i];
      out << (i > 0 ? "," : "") << "{\"name\":" << JsonString(p.name)
          << ",\"label\":" << JsonString(p.label) << ",\"named_by\":" << JsonString(p.named_by)
          << ",\"osm\":" << JsonString(OsmRef(p.osm_type, p.osm_id))
          << ",\"lat\":" << Num(p.lat_deg, 7) << ",\"lon\":" << Num(p.lon_deg, 7)
          << ",\"entrance\":" << (p.at_entrance ? "true" : "false") << "}";
    }
    out << "]}\n";
    return kToolExitOk;
  }
  out << places.size() << " places in " << options.map_path << "\n";
  for (const Place& p : places) {
    out << (p.name.empty() ? "(unnamed)" : p.name) << "  [" << p.label << "]  "
        << OsmRef(p.osm_type, p.osm_id) << "  " << Num(p.lat_deg, 7) << "," << Num(p.lon_deg, 7)
        << (p.at_entrance ? "  (entrance)" : "") << "\n";
  }
  return kToolExitOk;
}

int RunRouteTool(const RouteToolOptions& options, const RouteRequest& request, std::ostream& out,
                 std::ostream& err) {
  auto loaded = Load(options);
  if (!loaded.ok()) {
    err << "route: " << loaded.status().message() << "\n";
    return kToolExitError;
  }
  auto graph = RouteGraph::Build(loaded->map, options.profile, loaded->origin);
  if (!graph.ok()) {
    err << "route: " << graph.status().message() << "\n";
    return kToolExitError;
  }
  auto router = Router::Create(*graph, options.router);
  if (!router.ok()) {
    err << "route: " << router.status().message() << "\n";
    return kToolExitError;
  }
  auto places = PlaceIndex::Build(loaded->map, {});
  if (!places.ok()) {
    err << "route: " << places.status().message() << "\n";
    return kToolExitError;
  }
  Endpoint from;
  Endpoint to;
  if (const int rc = Resolve(*places, request.from, "--from", &from, err); rc != kToolExitOk) {
    return rc;
  }
  if (const int rc = Resolve(*places, request.to, "--to", &to, err); rc != kToolExitOk) return rc;

  const auto t0 = std::chrono::steady_clock::now();
  auto route = router->FindRoute(from.lat_deg, from.lon_deg, to.lat_deg, to.lon_deg);
  const auto t1 = std::chrono::steady_clock::now();
  if (!route.ok()) {
    err << "route: " << route.status().message() << "\n";
    if (!request.png_path.empty())
      (void)DrawRoutePng(loaded->map, *router, nullptr, request.png_path);
    return route.status().code() == core::StatusCode::kNotFound ? kToolExitNoRoute : kToolExitError;
  }
  const double query_us =
      static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count()) *
      1e-3;
  if (!request.png_path.empty()) {
    const core::Status png = DrawRoutePng(loaded->map, *router, &*route, request.png_path, 1600,
                                          request.from, request.to);
    if (!png.ok()) {
      err << "route: " << png.message() << "\n";
      return kToolExitError;
    }
  }
  const Route& r = *route;
  if (request.json) {
    out << "{\"map\":" << JsonString(options.map_path) << ",\"from\":" << EndpointJson(from, r.from)
        << ",\"to\":" << EndpointJson(to, r.to) << ",\"length_m\":" << Num(r.length_m, 3)
        << ",\"cost\":" << Num(r.cost, 3) << ",\"duration_s\":" << Num(r.duration_s, 2)
        << ",\"query_us\":" << Num(query_us, 1) << ",\"settled_nodes\":" << r.settled_nodes
        << ",\"origin\":[" << Num(loaded->origin.lat_deg, 7) << ","
        << Num(loaded->origin.lon_deg, 7) << "," << Num(loaded->origin.alt_m, 2) << "]"
        << ",\"waypoint_spacing_m\":" << Num(options.router.waypoint_spacing_m, 3)
        << ",\"osm_nodes\":[";
    for (std::size_t i = 0; i < r.osm_nodes.size(); ++i)
      out << (i > 0 ? "," : "") << r.osm_nodes[i];
    out << "],\"osm_ways\":[";
    std::int64_t last_way = 0;
    bool first = true;
    for (const std::int32_t e : r.edges) {
      const std::int64_t way = graph->edges()[static_cast<std::size_t>(e)].way_id;
      if (!first && way == last_way) continue;
      out << (first ? "" : ",") << way;
      first = false;
      last_way = way;
    }
    out << "],\"waypoints\":[";
    for (std::size_t i = 0; i < r.waypoints.size(); ++i) {
      out << (i > 0 ? "," : "") << "[" << Num(r.waypoints[i].lat_deg, 8) << ","
          << Num(r.waypoints[i].lon_deg, 8) << "]";
    }
    out << "],\"waypoints_enu\":[";
    for (std::size_t i = 0; i < r.waypoints.size(); ++i) {
      out << (i > 0 ? "," : "") << "[" << Num(r.waypoints[i].x_m, 3) << ","
          << Num(r.waypoints[i].y_m, 3) << "]";
    }
    out << "]}\n";
    return kToolExitOk;
  }
  auto name = [](const Endpoint& e) {
    return e.place != nullptr
               ? e.place->name + " (" + OsmRef(e.place->osm_type, e.place->osm_id) + ")"
               : e.query;
  };
  out << "route " << name(from) << " -> " << name(to) << "\n"
      << "  length " << Num(r.length_m, 1) << " m, about " << Num(r.duration_s, 0) << " s, "
      << r.osm_nodes.size() << " nodes, " << r.waypoints.size() << " waypoints\n"
      << "  start snapped " << Num(r.from.distance_m, 1) << " m, goal snapped "
      << Num(r.to.distance_m, 1) << " m; query " << Num(query_us, 0) << " us\n";
  if (!request.png_path.empty()) out << "  picture " << request.png_path << "\n";
  return kToolExitOk;
}

}  // namespace autopilot::mapping
