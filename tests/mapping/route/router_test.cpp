// Snapping, A* optimality against Dijkstra, no-route reasons, blocked-edge re-routing.

#include "autopilot/mapping/router.hpp"

#include <gtest/gtest.h>

#include <GeographicLib/Geodesic.hpp>
#include <cmath>
#include <queue>
#include <random>

#include "osm_snippet.hpp"

namespace autopilot::mapping {
namespace {

using testing::kSnippetOrigin;
using testing::SnippetNode;
using testing::SnippetWay;
using testing::SnippetXml;

// Builds map + graph, then a router on the graph's final address.
struct World {
  OsmMap map;
  std::unique_ptr<RouteGraph> graph;
  std::unique_ptr<Router> router;
};

World MakeWorld(const OsmMap& map, const GeoOrigin& origin, const RouteProfile& profile = {},
                const Router::Options& options = {}) {
  World w;
  w.map = map;
  auto graph = RouteGraph::Build(w.map, profile, origin);
  EXPECT_TRUE(graph.ok()) << graph.status().ToString();
  if (!graph.ok()) return w;
  w.graph = std::make_unique<RouteGraph>(std::move(*graph));
  auto router = Router::Create(*w.graph, options);
  EXPECT_TRUE(router.ok()) << router.status().ToString();
  if (router.ok()) w.router = std::make_unique<Router>(std::move(*router));
  return w;
}

World SnippetWorld(const std::vector<SnippetNode>& nodes, const std::vector<SnippetWay>& ways,
                   const RouteProfile& profile = {}) {
  auto map = ParseOsmXml(SnippetXml(nodes, ways), "snippet.osm");
  EXPECT_TRUE(map.ok()) << map.status().ToString();
  return MakeWorld(map.ok() ? *map : OsmMap{}, kSnippetOrigin, profile);
}

EdgePoint SnapXy(const Router& r, double x, double y) {
  auto p = r.SnapXy(x, y);
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return p.ok() ? *p : EdgePoint{};
}

EdgePoint AtOsmNode(const World& w, std::int64_t id) {
  auto p = w.router->AtNode(w.graph->NodeOfOsmId(id));
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return p.ok() ? *p : EdgePoint{};
}

// The unit square of side 100 m: 1 (0,0), 2 (100,0), 3 (100,100), 4 (0,100).
std::vector<SnippetNode> Square() {
  return {{1, 0, 0, {}}, {2, 100, 0, {}}, {3, 100, 100, {}}, {4, 0, 100, {}}};
}

TEST(RouterTest, SnapsOntoTheEdgeInteriorNotTheNearestNode) {
  World w = SnippetWorld({{1, 0, 0, {}}, {2, 100, 0, {}}, {3, 100, 80, {}}},
                         {{1, {1, 2, 3}, {{"highway", "footway"}}}});
  ASSERT_NE(w.router, nullptr);
  const EdgePoint p = SnapXy(*w.router, 30.0, 10.0);
  EXPECT_EQ(p.edge, w.graph->EdgeBetween(1, 2));
  EXPECT_NEAR(p.fraction, 0.3, 1e-4);
  EXPECT_NEAR(p.x_m, 30.0, testing::kPosTolM);
  EXPECT_NEAR(p.y_m, 0.0, testing::kPosTolM);
  EXPECT_NEAR(p.distance_m, 10.0, testing::kPosTolM);
  double lat = 0.0, lon = 0.0;
  testing::SnippetLatLon(30.0, 0.0, &lat, &lon);
  EXPECT_NEAR(p.lat_deg, lat, 2e-7);
  EXPECT_NEAR(p.lon_deg, lon, 2e-7);

  // By lat/lon too; the route starts at the projection and runs 70 m + 80 m.
  double qlat = 0.0, qlon = 0.0, glat = 0.0, glon = 0.0;
  testing::SnippetLatLon(30.0, 10.0, &qlat, &qlon);
  testing::SnippetLatLon(103.0, 80.0, &glat, &glon);
  auto route = w.router->FindRoute(qlat, qlon, glat, glon);
  ASSERT_TRUE(route.ok()) << route.status().ToString();
  EXPECT_NEAR(route->length_m, 150.0, 2 * testing::kPosTolM);
  EXPECT_EQ(route->osm_nodes, (std::vector<std::int64_t>{2, 3}));
  EXPECT_NEAR(route->to.distance_m, 3.0, testing::kPosTolM);
  EXPECT_NEAR(route->waypoints.front().x_m, 30.0, testing::kPosTolM);
  EXPECT_NEAR(route->waypoints.front().y_m, 0.0, testing::kPosTolM);
  EXPECT_NEAR(route->waypoints.back().y_m, 80.0, testing::kPosTolM);
  EXPECT_NEAR(route->duration_s, 150.0 / 1.2, 0.01);

  auto far = w.router->SnapXy(30.0, 500.0);
  ASSERT_FALSE(far.ok());
  EXPECT_NE(far.status().message().find("m from the nearest routable way"), std::string::npos);
}

TEST(RouterTest, WaypointsAreDenseAndKeepTheCorners) {
  World w = SnippetWorld(Square(), {{1, {1, 2, 3, 4, 1}, {{"highway", "footway"}}}});
  ASSERT_NE(w.router, nullptr);
  auto route = w.router->FindRoute(SnapXy(*w.router, 20, 1), SnapXy(*w.router, 100, 50));
  ASSERT_TRUE(route.ok()) << route.status().ToString();
  EXPECT_NEAR(route->length_m, 130.0, 0.01);
  const auto& wp = route->waypoints;
  ASSERT_GE(wp.size(), 2u);
  double polyline_m = 0.0;
  bool corner = false;
  for (std::size_t i = 1; i < wp.size(); ++i) {
    const double d = std::hypot(wp[i].x_m - wp[i - 1].x_m, wp[i].y_m - wp[i - 1].y_m);
    EXPECT_LE(d, 0.3 + 1e-9);
    EXPECT_GT(d, 0.0);
    polyline_m += d;
    const GraphNode& n2 = w.graph->nodes()[static_cast<std::size_t>(w.graph->NodeOfOsmId(2))];
    corner = corner || (wp[i].x_m == n2.x_m && wp[i].y_m == n2.y_m);
  }
  EXPECT_TRUE(corner) << "node 2 is a waypoint";
  EXPECT_NEAR(polyline_m, route->length_m, 0.01);
  EXPECT_EQ(wp.size(), static_cast<std::size_t>(std::ceil(80 / 0.3) + std::ceil(50 / 0.3) + 1));
  // lat/lon of the waypoints agree with their ENU position.
  for (std::size_t i = 0; i < wp.size(); i += 37) {
    double x = 0.0, y = 0.0;
    w.router->ToXy(wp[i].lat_deg, wp[i].lon_deg, &x, &y);
    EXPECT_NEAR(x, wp[i].x_m, 1e-6);
    EXPECT_NEAR(y, wp[i].y_m, 1e-6);
  }
}

TEST(RouterTest, OnOneEdgeBothWaysAndAgainstAOneway) {
  World w = SnippetWorld(Square(), {{1, {1, 2}, {{"highway", "service"}, {"oneway", "yes"}}},
                                    {2, {2, 3, 4, 1}, {{"highway", "footway"}}}});
  ASSERT_NE(w.router, nullptr);
  const EdgePoint a = SnapXy(*w.router, 20, 0);
  const EdgePoint b = SnapXy(*w.router, 60, 0);
  auto with = w.router->FindRoute(a, b);
  ASSERT_TRUE(with.ok()) << with.status().ToString();
  EXPECT_NEAR(with->length_m, 40.0, 1e-6);
  EXPECT_TRUE(with->osm_nodes.empty());
  EXPECT_EQ(with->edges.size(), 1u);
  auto against = w.router->FindRoute(b, a);
  ASSERT_TRUE(against.ok()) << against.status().ToString();
  EXPECT_NEAR(against->length_m, 40.0 + 300.0 + 20.0, 0.01);
  EXPECT_EQ(against->osm_nodes, (std::vector<std::int64_t>{2, 3, 4, 1}));
  auto dijkstra = w.router->FindRoute(b, a, Router::Search::kDijkstra);
  ASSERT_TRUE(dijkstra.ok());
  EXPECT_NEAR(dijkstra->cost, against->cost, 1e-9);
}

TEST(RouterTest, BlockedEdgeGivesTheKnownAlternative) {
  World w = SnippetWorld(Square(), {{1, {1, 2}, {{"highway", "footway"}}},
                                    {2, {2, 3, 4, 1}, {{"highway", "footway"}}}});
  ASSERT_NE(w.router, nullptr);
  const EdgePoint from = AtOsmNode(w, 1);
  const EdgePoint to = AtOsmNode(w, 2);
  auto direct = w.router->FindRoute(from, to);
  ASSERT_TRUE(direct.ok()) << direct.status().ToString();
  EXPECT_NEAR(direct->length_m, 100.0, 0.01);
  EXPECT_EQ(direct->osm_nodes, (std::vector<std::int64_t>{1, 2}));

  ASSERT_TRUE(w.router->BlockEdgeBetween(1, 2).ok());
  EXPECT_EQ(w.router->blocked_count(), 1);
  auto around = w.router->FindRoute(from, to);
  ASSERT_TRUE(around.ok()) << around.status().ToString();
  EXPECT_NEAR(around->length_m, 300.0, 0.01);
  EXPECT_EQ(around->osm_nodes, (std::vector<std::int64_t>{1, 4, 3, 2}));
  for (std::int32_t e : around->edges) EXPECT_FALSE(w.router->IsBlocked(e));

  // Blocked edges are not snapped to: a point beside 1-2 goes to a side of the square.
  const EdgePoint beside = SnapXy(*w.router, 50, 1);
  EXPECT_NE(beside.edge, w.graph->EdgeBetween(1, 2));
  EXPECT_NEAR(beside.distance_m, 50.0, testing::kPosTolM);

  ASSERT_TRUE(w.router->BlockEdgeBetween(4, 3).ok());
  NoRouteReason reason = NoRouteReason::kNone;
  auto none = w.router->FindRoute(from, to, Router::Search::kAStar, &reason);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(reason, NoRouteReason::kBlocked);
  EXPECT_NE(none.status().message().find("no route: 2 blocked edge(s)"), std::string::npos)
      << none.status().message();

  EXPECT_FALSE(w.router->BlockEdgeBetween(1, 3).ok());  // no such edge
  // Blocking where the planner stands: the nearest open edge, 4-1 here (x = 0).
  auto near = w.router->BlockEdgeNearXy(2, 50);
  ASSERT_TRUE(near.ok()) << near.status().ToString();
  EXPECT_EQ(*near, w.graph->EdgeBetween(4, 1));
  EXPECT_EQ(w.router->blocked_count(), 3);
  EXPECT_FALSE(w.router->BlockEdge(-1).ok());
  w.router->ClearBlocked();
  auto again = w.router->FindRoute(from, to);
  ASSERT_TRUE(again.ok());
  EXPECT_NEAR(again->length_m, 100.0, 0.01);
}

TEST(RouterTest, NoRouteBetweenComponents) {
  World w = SnippetWorld(
      {{1, 0, 0, {}}, {2, 50, 0, {}}, {3, 0, 60, {}}, {4, 50, 60, {}}, {5, 80, 60, {}}},
      {{1, {1, 2}, {{"highway", "footway"}}}, {2, {3, 4, 5}, {{"highway", "footway"}}}});
  ASSERT_NE(w.router, nullptr);
  NoRouteReason reason = NoRouteReason::kNone;
  auto r = w.router->FindRoute(SnapXy(*w.router, 10, 5), SnapXy(*w.router, 10, 55),
                               Router::Search::kAStar, &reason);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(reason, NoRouteReason::kDifferentComponents);
  EXPECT_EQ(r.status().code(), core::StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("different connected components"), std::string::npos);
  EXPECT_NE(r.status().message().find("component 1 of 2 nodes"), std::string::npos)
      << r.status().message();
}

TEST(RouterTest, SnapToLargestComponentIgnoresIslands) {
  auto map = ParseOsmXml(
      SnippetXml({{1, 0, 0, {}}, {2, 50, 0, {}}, {3, 0, 60, {}}, {4, 50, 60, {}}, {5, 80, 60, {}}},
                 {{1, {1, 2}, {{"highway", "footway"}}}, {2, {3, 4, 5}, {{"highway", "footway"}}}}),
      "islands.osm");
  ASSERT_TRUE(map.ok());
  Router::Options o;
  o.snap_to_largest_component = true;
  World w = MakeWorld(*map, kSnippetOrigin, {}, o);
  ASSERT_NE(w.router, nullptr);
  const EdgePoint p = SnapXy(*w.router, 10, 5);
  EXPECT_EQ(w.graph
                ->nodes()[static_cast<std::size_t>(
                    w.graph->edges()[static_cast<std::size_t>(p.edge)].from)]
                .component,
            0);
  EXPECT_NEAR(p.distance_m, 55.0, testing::kPosTolM);
}

TEST(RouterTest, OnewayDeadEndHasNoWayBack) {
  World w = SnippetWorld({{1, 0, 0, {}}, {2, 60, 0, {}}},
                         {{1, {1, 2}, {{"highway", "service"}, {"oneway", "yes"}}}});
  ASSERT_NE(w.router, nullptr);
  NoRouteReason reason = NoRouteReason::kNone;
  auto back =
      w.router->FindRoute(AtOsmNode(w, 2), AtOsmNode(w, 1), Router::Search::kAStar, &reason);
  ASSERT_FALSE(back.ok());
  EXPECT_EQ(reason, NoRouteReason::kOneway);
  EXPECT_NE(back.status().message().find("one-way"), std::string::npos);
  auto forth = w.router->FindRoute(AtOsmNode(w, 1), AtOsmNode(w, 2));
  ASSERT_TRUE(forth.ok());
  EXPECT_NEAR(forth->length_m, 60.0, 0.01);
}

TEST(RouterTest, HeuristicIsALowerBoundOfTheGeodesic) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> lat(-85.0, 85.0), lon(-180.0, 180.0), d(-0.01, 0.01);
  const GeographicLib::Geodesic& geod = GeographicLib::Geodesic::WGS84();
  for (int i = 0; i < 5000; ++i) {
    const double la = lat(rng), lo = lon(rng);
    // Half the pairs close together (the router's case), half anywhere on Earth.
    const double lb = i % 2 == 0 ? std::clamp(la + d(rng), -89.9, 89.9) : lat(rng);
    const double lob = i % 2 == 0 ? lo + d(rng) : lon(rng);
    double s12 = 0.0;
    geod.Inverse(la, lo, lb, lob, s12);
    EXPECT_LE(GeodesicLowerBoundM(la, lo, lb, lob), s12 * (1.0 + 1e-12) + 1e-9)
        << la << "," << lo << " -> " << lb << "," << lob;
  }
}

// Textbook Dijkstra over the edge list (not the router's arcs), node to node.
double ReferenceCost(const RouteGraph& g, std::int32_t s, std::int32_t t, const Router& r) {
  std::vector<std::vector<std::pair<std::int32_t, double>>> adj(g.nodes().size());
  for (std::size_t i = 0; i < g.edges().size(); ++i) {
    const GraphEdge& e = g.edges()[i];
    if (r.IsBlocked(static_cast<std::int32_t>(i))) continue;
    if (e.forward) adj[static_cast<std::size_t>(e.from)].push_back({e.to, e.cost});
    if (e.backward) adj[static_cast<std::size_t>(e.to)].push_back({e.from, e.cost});
  }
  std::vector<double> dist(g.nodes().size(), std::numeric_limits<double>::infinity());
  using Entry = std::pair<double, std::int32_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> q;
  dist[static_cast<std::size_t>(s)] = 0.0;
  q.emplace(0.0, s);
  while (!q.empty()) {
    const auto [d, v] = q.top();
    q.pop();
    if (d > dist[static_cast<std::size_t>(v)]) continue;
    for (const auto& [u, c] : adj[static_cast<std::size_t>(v)]) {
      if (d + c < dist[static_cast<std::size_t>(u)]) {
        dist[static_cast<std::size_t>(u)] = d + c;
        q.emplace(d + c, u);
      }
    }
  }
  return dist[static_cast<std::size_t>(t)];
}

// Random point pairs (A* vs Dijkstra through the virtual end edges) and random node pairs
// (A* vs the textbook reference).
void CompareSearches(const World& w, double min_x, double max_x, double min_y, double max_y,
                     int pairs, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(min_x, max_x), uy(min_y, max_y);
  std::uniform_int_distribution<std::int32_t> un(
      0, static_cast<std::int32_t>(w.graph->nodes().size()) - 1);
  long settled_astar = 0, settled_dijkstra = 0;
  int found = 0;
  for (int i = 0; i < pairs; ++i) {
    auto a = w.router->SnapXy(ux(rng), uy(rng));
    auto b = w.router->SnapXy(ux(rng), uy(rng));
    if (!a.ok() || !b.ok()) continue;
    NoRouteReason ra = NoRouteReason::kNone, rd = NoRouteReason::kNone;
    auto astar = w.router->FindRoute(*a, *b, Router::Search::kAStar, &ra);
    auto dijkstra = w.router->FindRoute(*a, *b, Router::Search::kDijkstra, &rd);
    ASSERT_EQ(astar.ok(), dijkstra.ok());
    EXPECT_EQ(ra, rd);
    if (!astar.ok()) continue;
    ++found;
    EXPECT_NEAR(astar->cost, dijkstra->cost, 1e-9 * std::max(1.0, dijkstra->cost)) << "pair " << i;
    settled_astar += astar->settled_nodes;
    settled_dijkstra += dijkstra->settled_nodes;

    const std::int32_t s = un(rng), t = un(rng);
    auto ns = w.router->AtNode(s);
    auto nt = w.router->AtNode(t);
    ASSERT_TRUE(ns.ok() && nt.ok());
    const double ref = ReferenceCost(*w.graph, s, t, *w.router);
    auto nr = w.router->FindRoute(*ns, *nt);
    if (std::isinf(ref)) {
      EXPECT_FALSE(nr.ok());
    } else {
      ASSERT_TRUE(nr.ok()) << nr.status().ToString();
      EXPECT_NEAR(nr->cost, ref, 1e-9 * std::max(1.0, ref));
    }
  }
  EXPECT_GT(found, pairs / 2);
  EXPECT_LT(settled_astar, settled_dijkstra) << "the heuristic prunes";
}

TEST(RouterTest, AStarEqualsDijkstraOnARandomGrid) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> jitter(-4.0, 4.0), u(0.0, 1.0);
  const int n = 25;
  std::vector<SnippetNode> nodes;
  std::vector<SnippetWay> ways;
  auto id = [n](int i, int j) { return static_cast<std::int64_t>(1 + i * n + j); };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j)
      nodes.push_back({id(i, j), 20.0 * j + jitter(rng), 20.0 * i + jitter(rng), {}});
  }
  const char* types[] = {"footway", "path", "service", "residential", "cycleway"};
  std::int64_t way_id = 1;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      for (int dir = 0; dir < 2; ++dir) {
        const int i2 = i + dir, j2 = j + 1 - dir;
        if (i2 >= n || j2 >= n || u(rng) < 0.15) continue;
        OsmTags tags = {{"highway", types[static_cast<int>(u(rng) * 5) % 5]}};
        if (u(rng) < 0.2) tags.push_back({"oneway", u(rng) < 0.5 ? "yes" : "-1"});
        if (u(rng) < 0.1) tags.push_back({"surface", "gravel"});
        ways.push_back({way_id++, {id(i, j), id(i2, j2)}, tags});
      }
    }
  }
  World w = SnippetWorld(nodes, ways);
  ASSERT_NE(w.router, nullptr);
  CompareSearches(w, -10, 500, -10, 500, 300, 1);
  // With some edges blocked as well.
  for (std::int32_t e = 0; e < static_cast<std::int32_t>(w.graph->edges().size()); e += 9) {
    ASSERT_TRUE(w.router->BlockEdge(e).ok());
  }
  CompareSearches(w, -10, 500, -10, 500, 100, 2);
}

TEST(RouterTest, AStarEqualsDijkstraOnTheCampus) {
  auto map = LoadOsmFile(testing::CampusMap());
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  World w = MakeWorld(*map, testing::kCampusOrigin);
  ASSERT_NE(w.router, nullptr);
  CompareSearches(w, -330, 330, -280, 280, 300, 3);
}

TEST(RouterTest, CampusRerouteAvoidsABlockedEdge) {
  auto map = LoadOsmFile(testing::CampusMap());
  ASSERT_TRUE(map.ok());
  World w = MakeWorld(*map, testing::kCampusOrigin);
  ASSERT_NE(w.router, nullptr);
  const EdgePoint a = SnapXy(*w.router, -250, -200);
  const EdgePoint b = SnapXy(*w.router, 150, 150);
  auto first = w.router->FindRoute(a, b);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  ASSERT_GE(first->edges.size(), 3u);
  const std::int32_t middle = first->edges[first->edges.size() / 2];
  ASSERT_TRUE(w.router->BlockEdge(middle).ok());
  auto second = w.router->FindRoute(a, b);
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  EXPECT_GT(second->cost, first->cost);
  for (std::int32_t e : second->edges) EXPECT_NE(e, middle);
  const double ref = second->cost;
  auto dijkstra = w.router->FindRoute(a, b, Router::Search::kDijkstra);
  ASSERT_TRUE(dijkstra.ok());
  EXPECT_NEAR(dijkstra->cost, ref, 1e-9 * ref);
}

TEST(RouterTest, OptionsValidate) {
  Router::Options o;
  EXPECT_TRUE(o.Validate().ok());
  o.waypoint_spacing_m = 0.0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.max_snap_distance_m = -1.0;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace autopilot::mapping
