// Properties the shipped campus map promises (maps/campus/README.md), checked on the OSM file
// itself with libosmium and GeographicLib, independently of sim::World.

#include <gtest/gtest.h>

#include <GeographicLib/Geodesic.hpp>
#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <functional>
#include <map>
#include <numeric>
#include <osmium/handler.hpp>
#include <osmium/io/any_input.hpp>
#include <osmium/visitor.hpp>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include "autopilot/sim/site.hpp"

namespace autopilot::sim {
namespace {

using Tags = std::map<std::string, std::string>;

struct Map {
  struct Node {
    double lat_deg, lon_deg;
    Tags tags;
  };
  struct Way {
    std::vector<std::int64_t> refs;
    Tags tags;
  };
  std::unordered_map<std::int64_t, Node> nodes;
  std::vector<Way> ways;
};

class Loader : public osmium::handler::Handler {
 public:
  explicit Loader(Map* map) : map_(map) {}
  void node(const osmium::Node& n) {
    Tags tags;
    for (const auto& t : n.tags()) tags[t.key()] = t.value();
    map_->nodes[n.id()] = {n.location().lat(), n.location().lon(), tags};
  }
  void way(const osmium::Way& w) {
    Map::Way way;
    for (const auto& r : w.nodes()) way.refs.push_back(r.ref());
    for (const auto& t : w.tags()) way.tags[t.key()] = t.value();
    map_->ways.push_back(way);
  }

 private:
  Map* map_;
};

class CampusMapTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    map_ = new Map();
    osmium::io::Reader reader(std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/campus.osm");
    Loader loader(map_);
    osmium::apply(reader, loader);
    reader.close();
  }
  static void TearDownTestSuite() { delete map_; }
  static bool Has(const Tags& t, const std::string& k, const std::string& v = "") {
    auto it = t.find(k);
    return it != t.end() && (v.empty() || it->second == v);
  }
  static Map* map_;
};
Map* CampusMapTest::map_ = nullptr;

TEST_F(CampusMapTest, HasAtLeastTwoKilometresOfMixedHighways) {
  const auto& geod = GeographicLib::Geodesic::WGS84();
  double total_m = 0.0;
  std::map<std::string, double> by_type_m;
  for (const auto& w : map_->ways) {
    if (!Has(w.tags, "highway")) continue;
    for (std::size_t i = 0; i + 1 < w.refs.size(); ++i) {
      const auto& a = map_->nodes.at(w.refs[i]);
      const auto& b = map_->nodes.at(w.refs[i + 1]);
      double s12 = 0.0;
      geod.Inverse(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg, s12);
      total_m += s12;
      by_type_m[w.tags.at("highway")] += s12;
    }
  }
  EXPECT_GE(total_m, 2000.0);
  for (const char* type : {"service", "residential", "footway", "path"}) {
    EXPECT_GT(by_type_m[type], 50.0) << type;
  }
  bool service_kind = false;
  bool private_access = false;
  for (const auto& w : map_->ways) {
    service_kind = service_kind || (Has(w.tags, "highway", "service") && Has(w.tags, "service"));
    private_access = private_access || Has(w.tags, "access", "private");
  }
  EXPECT_TRUE(service_kind);
  EXPECT_TRUE(private_access);
}

// Highway graph over OSM nodes.
struct Graph {
  std::unordered_map<std::int64_t, int> degree;
  std::vector<std::pair<std::int64_t, std::int64_t>> edges;
};

Graph HighwayGraph(const Map& map, bool skip_roundabouts) {
  Graph g;
  for (const auto& w : map.ways) {
    if (w.tags.count("highway") == 0) continue;
    if (skip_roundabouts && w.tags.count("junction") != 0) continue;
    for (std::size_t i = 0; i + 1 < w.refs.size(); ++i) {
      g.edges.emplace_back(w.refs[i], w.refs[i + 1]);
      ++g.degree[w.refs[i]];
      ++g.degree[w.refs[i + 1]];
    }
  }
  return g;
}

TEST_F(CampusMapTest, HasLoopsBesidesTheRoundaboutAndADeadEnd) {
  const Graph g = HighwayGraph(*map_, /*skip_roundabouts=*/true);
  std::unordered_map<std::int64_t, std::int64_t> parent;
  std::function<std::int64_t(std::int64_t)> find = [&](std::int64_t x) {
    if (parent.count(x) == 0) parent[x] = x;
    return parent[x] == x ? x : parent[x] = find(parent[x]);
  };
  int cycles = 0;
  for (const auto& [a, b] : g.edges) {
    const auto ra = find(a);
    const auto rb = find(b);
    if (ra == rb) {
      ++cycles;
    } else {
      parent[ra] = rb;
    }
  }
  EXPECT_GE(cycles, 2);  // independent loops of the network, roundabout aside

  int dead_ends = 0;
  for (const auto& [id, degree] : HighwayGraph(*map_, false).degree) {
    if (degree == 1 && Has(map_->nodes.at(id).tags, "noexit", "yes")) ++dead_ends;
  }
  EXPECT_GE(dead_ends, 1);
}

TEST_F(CampusMapTest, HasAGateOnAWayAndARoundabout) {
  std::set<std::int64_t> on_highway;
  int roundabouts = 0;
  for (const auto& w : map_->ways) {
    if (!Has(w.tags, "highway")) continue;
    on_highway.insert(w.refs.begin(), w.refs.end());
    if (Has(w.tags, "junction", "roundabout")) {
      ++roundabouts;
      EXPECT_EQ(w.refs.front(), w.refs.back()) << "a roundabout is a closed way";
      EXPECT_EQ(w.tags.count("oneway"), 0u) << "oneway is implied by junction=roundabout";
    }
  }
  EXPECT_EQ(roundabouts, 1);
  int gates = 0;
  for (const auto& [id, n] : map_->nodes) {
    if (!Has(n.tags, "barrier", "gate")) continue;
    EXPECT_TRUE(on_highway.count(id)) << "gate node " << id << " is on no highway";
    EXPECT_TRUE(Has(n.tags, "access") || Has(n.tags, "motor_vehicle"));
    ++gates;
  }
  EXPECT_GE(gates, 1);
}

TEST_F(CampusMapTest, HasFifteenNamedPlacesTaggedAsMappersTagThem) {
  std::set<std::string> names;
  std::set<std::string> tags;
  auto collect = [&](const Tags& t) {
    for (const auto& [k, v] : t) tags.insert(k + "=" + v);
    if (Has(t, "name") && !Has(t, "highway")) names.insert(t.at("name"));
  };
  for (const auto& [id, n] : map_->nodes) collect(n.tags);
  for (const auto& w : map_->ways) {
    if (Has(w.tags, "building")) {
      EXPECT_EQ(w.refs.front(), w.refs.back()) << "building " << w.tags.at("building");
    }
    if (!Has(w.tags, "highway")) collect(w.tags);
  }
  // Bus stops are highway=* nodes but places; count them back.
  for (const auto& [id, n] : map_->nodes) {
    if (Has(n.tags, "highway", "bus_stop") && Has(n.tags, "name")) names.insert(n.tags.at("name"));
  }
  EXPECT_GE(names.size(), 15u);
  for (const char* t : {"amenity=library", "amenity=canteen", "amenity=cafe", "amenity=parking",
                        "building=dormitory", "leisure=sports_centre", "building=gatehouse",
                        "building=university", "entrance=main", "barrier=gate"}) {
    EXPECT_TRUE(tags.count(t)) << t;
  }
}

TEST_F(CampusMapTest, IsCampusSizedAroundTheSiteOrigin) {
  auto site = LoadSite(std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/site.toml");
  ASSERT_TRUE(site.ok()) << site.status().ToString();
  const GeographicLib::LocalCartesian frame(site->origin.lat_deg, site->origin.lon_deg,
                                            site->origin.alt_m);
  double lo_x = 1e9, lo_y = 1e9, hi_x = -1e9, hi_y = -1e9;
  for (const auto& [id, n] : map_->nodes) {
    double x, y, z;
    frame.Forward(n.lat_deg, n.lon_deg, site->origin.alt_m, x, y, z);
    lo_x = std::min(lo_x, x);
    lo_y = std::min(lo_y, y);
    hi_x = std::max(hi_x, x);
    hi_y = std::max(hi_y, y);
  }
  EXPECT_LT(hi_x - lo_x, 700.0);
  EXPECT_GT(hi_x - lo_x, 500.0);
  EXPECT_LT(hi_y - lo_y, 600.0);
  EXPECT_GT(hi_y - lo_y, 400.0);
  EXPECT_TRUE(lo_x < 0 && hi_x > 0 && lo_y < 0 && hi_y > 0) << "origin inside the map";
}

}  // namespace
}  // namespace autopilot::sim
