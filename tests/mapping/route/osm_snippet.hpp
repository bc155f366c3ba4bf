#pragma once
// Small hand-made OSM XML snippets for the route tests: nodes placed in local metres (ENU around
// kSnippetOrigin), ways with tags, written as OSM XML 0.6. Coordinates have OSM's 7 decimals
// (libosmium keeps 1e-7 degrees), so positions are exact to about 1 cm: tests compare at kPosTolM.

#include <GeographicLib/LocalCartesian.hpp>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "autopilot/mapping/osm_map.hpp"
#include "autopilot/mapping/route_graph.hpp"

namespace autopilot::mapping::testing {

inline constexpr GeoOrigin kSnippetOrigin{47.0, 8.0, 0.0};
inline constexpr double kPosTolM = 0.012;  // 1e-7 degrees of latitude is 1.1 cm

struct SnippetNode {
  std::int64_t id = 0;
  double x_m = 0.0;  // east of kSnippetOrigin
  double y_m = 0.0;  // north
  OsmTags tags;
};

struct SnippetWay {
  std::int64_t id = 0;
  std::vector<std::int64_t> refs;
  OsmTags tags;
};

inline void SnippetLatLon(double x_m, double y_m, double* lat, double* lon) {
  const GeographicLib::LocalCartesian frame(kSnippetOrigin.lat_deg, kSnippetOrigin.lon_deg, 0.0);
  double h = 0.0;
  frame.Reverse(x_m, y_m, 0.0, *lat, *lon, h);
}

inline std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"') {
      out += "&quot;";
    } else if (c == '&') {
      out += "&amp;";
    } else if (c == '<') {
      out += "&lt;";
    } else {
      out += c;
    }
  }
  return out;
}

inline std::string SnippetXml(const std::vector<SnippetNode>& nodes,
                              const std::vector<SnippetWay>& ways) {
  std::string xml = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<osm version=\"0.6\">\n";
  for (const SnippetNode& n : nodes) {
    double lat = 0.0, lon = 0.0;
    SnippetLatLon(n.x_m, n.y_m, &lat, &lon);
    char buf[160];
    std::snprintf(buf, sizeof(buf), "  <node id=\"%lld\" lat=\"%.7f\" lon=\"%.7f\">\n",
                  static_cast<long long>(n.id), lat, lon);
    xml += buf;
    for (const auto& [k, v] : n.tags) xml += "    <tag k=\"" + k + "\" v=\"" + Escape(v) + "\"/>\n";
    xml += "  </node>\n";
  }
  for (const SnippetWay& w : ways) {
    xml += "  <way id=\"" + std::to_string(w.id) + "\">\n";
    for (std::int64_t r : w.refs) xml += "    <nd ref=\"" + std::to_string(r) + "\"/>\n";
    for (const auto& [k, v] : w.tags) xml += "    <tag k=\"" + k + "\" v=\"" + Escape(v) + "\"/>\n";
    xml += "  </way>\n";
  }
  return xml + "</osm>\n";
}

inline std::string SourceDir() { return AUTOPILOT_SOURCE_DIR; }
inline std::string CampusMap() { return SourceDir() + "/maps/campus/campus.osm"; }
inline constexpr GeoOrigin kCampusOrigin{47.25, 8.0, 480.0};  // maps/campus/site.toml

}  // namespace autopilot::mapping::testing
