// `autopilot site init`'s core: a site folder from an OSM file, its profile from the highway
// types the map has, and the report. On real campuses (the committed Montgomery College export;
// Northwestern too when ../shared/data is there): every route over the written profile's graph
// costs what a brute-force Dijkstra says.

#include "autopilot/sim/site_init.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <queue>
#include <random>
#include <string>
#include <vector>

#include "autopilot/mapping/osm_map.hpp"
#include "autopilot/mapping/route_graph.hpp"
#include "autopilot/mapping/router.hpp"

namespace autopilot::sim {
namespace {

namespace fs = std::filesystem;

// A square of footways, a primary road joining it to a second square, a motorway and steps, two
// buildings and three named places (one far off every way).
const char* kMap = R"(<?xml version='1.0' encoding='UTF-8'?>
<osm version='0.6' generator='test'>
  <node id='1' lat='47.2500' lon='8.0000'><tag k='name' v='Gate'/></node>
  <node id='2' lat='47.2505' lon='8.0000'/>
  <node id='3' lat='47.2505' lon='8.0007'/>
  <node id='4' lat='47.2500' lon='8.0007'/>
  <node id='5' lat='47.2500' lon='8.0030'/>
  <node id='6' lat='47.2505' lon='8.0030'><tag k='name' v='Library'/></node>
  <node id='7' lat='47.2400' lon='8.0000'/>
  <node id='8' lat='47.2400' lon='8.0100'/>
  <node id='9' lat='47.2600' lon='8.0200'><tag k='name' v='Far Kiosk'/><tag k='shop' v='kiosk'/></node>
  <node id='20' lat='47.2502' lon='8.0002'/>
  <node id='21' lat='47.2503' lon='8.0002'/>
  <node id='22' lat='47.2503' lon='8.0004'/>
  <way id='100'><nd ref='1'/><nd ref='2'/><nd ref='3'/><nd ref='4'/><nd ref='1'/><tag k='highway' v='footway'/></way>
  <way id='101'><nd ref='4'/><nd ref='5'/><tag k='highway' v='primary'/></way>
  <way id='102'><nd ref='5'/><nd ref='6'/><tag k='highway' v='footway'/></way>
  <way id='103'><nd ref='7'/><nd ref='8'/><tag k='highway' v='motorway'/></way>
  <way id='104'><nd ref='2'/><nd ref='6'/><tag k='highway' v='steps'/></way>
  <way id='105'><nd ref='20'/><nd ref='21'/><nd ref='22'/><nd ref='20'/><tag k='building' v='yes'/></way>
</osm>
)";

std::string WriteMap(const std::string& dir) {
  fs::create_directories(dir);
  const std::string path = dir + "/small_campus.osm";
  std::ofstream(path) << kMap;
  return path;
}

TEST(SiteInitTest, WritesASiteWhoseProfileRoutesTheMapsRoads) {
  const std::string tmp = ::testing::TempDir() + "/site_init";
  fs::remove_all(tmp);
  const std::string map = WriteMap(tmp + "/in");
  SiteInitOptions o;
  o.map_path = map;
  o.out_dir = tmp + "/site";
  auto report = InitSite(o);
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  EXPECT_TRUE(fs::exists(tmp + "/site/small_campus.osm"));
  auto site = LoadSite(report->site_path);
  ASSERT_TRUE(site.ok()) << site.status().ToString();
  EXPECT_EQ(site->name, "small_campus");
  // The median of the highway nodes, not the far-off corner the motorway drags in.
  EXPECT_NEAR(site->origin.lat_deg, 47.2500, 0.0006);
  EXPECT_NEAR(site->origin.lon_deg, 8.0007, 0.003);
  std::map<std::string, HighwayCount> by_type;
  for (const HighwayCount& h : report->highways) by_type[h.type] = h;
  EXPECT_TRUE(by_type.at("primary").routable);
  EXPECT_TRUE(by_type.at("footway").routable);
  EXPECT_EQ(by_type.at("footway").ways, 2);
  EXPECT_FALSE(by_type.at("motorway").routable);
  EXPECT_FALSE(by_type.at("steps").routable);
  EXPECT_DOUBLE_EQ(site->way_width_m.at("primary"), DefaultWayWidthsM().at("primary"));
  EXPECT_EQ(report->building_outlines, 1);
  // Gate and Library lie on the one component; the kiosk is 1 km off every way.
  EXPECT_EQ(report->component_nodes.size(), 1u);
  EXPECT_EQ(report->named_places, 3);
  EXPECT_EQ(report->places_on_largest, 2);
  EXPECT_EQ(report->unreachable_places, std::vector<std::string>{"Far Kiosk"});
  ASSERT_FALSE(report->warnings.empty());
  EXPECT_NE(report->warnings.front().find("1 of 3 named places"), std::string::npos);
  const std::string text = FormatSiteReport(*report);
  EXPECT_NE(text.find("primary"), std::string::npos) << text;
  EXPECT_NE(text.find("excluded"), std::string::npos) << text;

  // Gate -> Library goes over the primary road (the steps are excluded): 4 -> 5 is on it.
  auto osm = mapping::LoadOsmFile(site->map_path);
  ASSERT_TRUE(osm.ok());
  auto graph = mapping::RouteGraph::Build(
      *osm, site->route, {site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m});
  ASSERT_TRUE(graph.ok()) << graph.status().ToString();
  auto router = mapping::Router::Create(*graph, {});
  ASSERT_TRUE(router.ok());
  auto route = router->FindRoute(47.2500, 8.0000, 47.2505, 8.0030);
  ASSERT_TRUE(route.ok()) << route.status().ToString();
  EXPECT_NE(std::find(route->osm_nodes.begin(), route->osm_nodes.end(), 5), route->osm_nodes.end());

  // A second init into the same folder would overwrite an edited site.toml: refused.
  auto again = InitSite(o);
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.status().code(), core::StatusCode::kAlreadyExists);
  // An origin given is kept.
  o.out_dir = tmp + "/site2";
  o.origin = GeoOrigin{47.0, 8.5, 0.0};
  auto given = InitSite(o);
  ASSERT_TRUE(given.ok());
  EXPECT_DOUBLE_EQ(LoadSite(given->site_path)->origin.lon_deg, 8.5);
}

TEST(SiteInitTest, TheDefaultProfileGainsOnlyTheRoadsTheMapHas) {
  const auto p = ProfileForHighways({"footway", "tertiary", "motorway"});
  int tertiary = 0, primary = 0, motorway = 0;
  for (const auto& r : p.highways) {
    tertiary += r.highway == "tertiary";
    primary += r.highway == "primary";
    motorway += r.highway == "motorway";
    if (r.highway == "tertiary") {
      EXPECT_GT(r.cost_factor, 1.6);  // dearer than every path
    }
  }
  EXPECT_EQ(tertiary, 1);
  EXPECT_EQ(primary, 0);
  EXPECT_EQ(motorway, 0);
  EXPECT_EQ(p.highways.size(), mapping::RouteProfile{}.highways.size() + 1);
}

// Dijkstra by brute force over the graph's edges (each direction the edge allows), node to node.
double BruteForceCost(const mapping::RouteGraph& g, std::int32_t from, std::int32_t to) {
  const std::size_t n = g.nodes().size();
  std::vector<std::vector<std::pair<std::int32_t, double>>> adj(n);
  for (const mapping::GraphEdge& e : g.edges()) {
    if (e.forward) adj[static_cast<std::size_t>(e.from)].emplace_back(e.to, e.cost);
    if (e.backward) adj[static_cast<std::size_t>(e.to)].emplace_back(e.from, e.cost);
  }
  std::vector<double> d(n, std::numeric_limits<double>::infinity());
  using Item = std::pair<double, std::int32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  d[static_cast<std::size_t>(from)] = 0.0;
  q.emplace(0.0, from);
  while (!q.empty()) {
    const auto [c, u] = q.top();
    q.pop();
    if (c > d[static_cast<std::size_t>(u)]) continue;
    if (u == to) return c;
    for (const auto& [v, w] : adj[static_cast<std::size_t>(u)]) {
      if (c + w < d[static_cast<std::size_t>(v)]) {
        d[static_cast<std::size_t>(v)] = c + w;
        q.emplace(c + w, v);
      }
    }
  }
  return std::numeric_limits<double>::infinity();
}

TEST(SiteInitTest, OnRealCampusesRoutesCostWhatDijkstraSays) {
  const std::string shared = std::string(AUTOPILOT_SOURCE_DIR) + "/../shared/data/osm/";
  const std::string ours = std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/osm_real/";
  int checked_maps = 0;
  for (const std::string& map :
       {ours + "montgomery-college-rockville.osm", shared + "northwestern-evanston.osm"}) {
    const std::string name = fs::path(map).filename().string();
    if (!fs::exists(map)) continue;
    SiteInitOptions o;
    o.map_path = map;
    o.out_dir = ::testing::TempDir() + "/site_shared_" + fs::path(name).stem().string();
    fs::remove_all(o.out_dir);
    auto report = InitSite(o);
    ASSERT_TRUE(report.ok()) << report.status().ToString();
    auto site = LoadSite(report->site_path);
    ASSERT_TRUE(site.ok());
    auto osm = mapping::LoadOsmFile(site->map_path);
    ASSERT_TRUE(osm.ok());
    auto graph = mapping::RouteGraph::Build(
        *osm, site->route, {site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m});
    ASSERT_TRUE(graph.ok());
    auto router = mapping::Router::Create(*graph, {});
    ASSERT_TRUE(router.ok());
    std::vector<std::int32_t> largest;
    for (std::size_t i = 0; i < graph->nodes().size(); ++i) {
      if (graph->nodes()[i].component == 0) largest.push_back(static_cast<std::int32_t>(i));
    }
    ASSERT_GT(largest.size(), 100u);
    std::mt19937 rng(7);
    std::uniform_int_distribution<std::size_t> pick(0, largest.size() - 1);
    int routed = 0;
    for (int k = 0; k < 60; ++k) {
      const std::int32_t a = largest[pick(rng)];
      const std::int32_t b = largest[pick(rng)];
      const double expected = BruteForceCost(*graph, a, b);
      auto r = router->FindRoute(*router->AtNode(a), *router->AtNode(b));
      if (!std::isfinite(expected)) {
        EXPECT_FALSE(r.ok());  // one-way rules can leave no path
        continue;
      }
      ASSERT_TRUE(r.ok()) << name << " " << a << " -> " << b;
      EXPECT_NEAR(r->cost, expected, 1e-6 * std::max(1.0, expected)) << name;
      ++routed;
    }
    EXPECT_GT(routed, 40) << name;
    ++checked_maps;
  }
  EXPECT_GE(checked_maps, 1);  // the committed copy at least
}

}  // namespace
}  // namespace autopilot::sim
