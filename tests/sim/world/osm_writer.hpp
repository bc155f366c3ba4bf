#pragma once
// Test helper: a tiny OSM XML 0.6 file drawn in ENU metres, for sim::World tests.

#include <GeographicLib/LocalCartesian.hpp>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

namespace autopilot::sim::testing {

// A tiny OSM file drawn in ENU metres around (lat0, lon0, alt0).
class OsmWriter {
 public:
  explicit OsmWriter(double lat0 = 52.1, double lon0 = 4.3, double alt0 = 10.0)
      : frame_(lat0, lon0, alt0) {}

  int Node(double x, double y, const std::string& tags = "", const std::string& extra = "") {
    double lat, lon, h;
    frame_.Reverse(x, y, 0.0, lat, lon, h);
    char buf[200];
    std::snprintf(buf, sizeof(buf), "  <node id='%d' %s lat='%.9f' lon='%.9f'>", ++id_,
                  extra.c_str(), lat, lon);
    out_ << buf << tags << "</node>\n";
    return id_;
  }
  void Way(const std::vector<int>& refs, const std::string& tags, const std::string& extra = "") {
    out_ << "  <way id='" << ++id_ << "' " << extra << ">";
    for (int r : refs) out_ << "<nd ref='" << r << "'/>";
    out_ << tags << "</way>\n";
  }
  // Counter-clockwise rectangle as a closed way.
  void Box(double x0, double y0, double x1, double y1, const std::string& tags,
           const std::string& extra = "") {
    const int a = Node(x0, y0), b = Node(x1, y0), c = Node(x1, y1), d = Node(x0, y1);
    Way({a, b, c, d, a}, tags, extra);
  }
  std::string Xml() const {
    return "<?xml version='1.0' encoding='UTF-8'?>\n<osm version='0.6' generator='test'>\n" +
           out_.str() + "</osm>\n";
  }

 private:
  GeographicLib::LocalCartesian frame_;
  std::ostringstream out_;
  int id_ = 0;
};

inline std::string Tag(const std::string& k, const std::string& v) {
  return "<tag k='" + k + "' v='" + v + "'/>";
}

}  // namespace autopilot::sim::testing
