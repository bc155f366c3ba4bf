// The real OSM extract in ../shared/data/osm (Monaco, GraphHopper's test file): it loads, its
// graph builds, and the router joins two real named places; skipped when the data is absent.

#include <gtest/gtest.h>

#include <filesystem>

#include "autopilot/mapping/places.hpp"
#include "autopilot/mapping/router.hpp"
#include "osm_snippet.hpp"

namespace autopilot::mapping {
namespace {

std::string MonacoPath() { return testing::SourceDir() + "/../shared/data/osm/monaco.osm"; }

// A city robot also uses the pavements of the bigger streets.
RouteProfile CityProfile() {
  RouteProfile p;
  p.highways.push_back({"tertiary", 1.5, 1.8, false});
  p.highways.push_back({"secondary", 1.5, 2.0, false});
  p.highways.push_back({"primary", 1.5, 2.2, false});
  p.highways.push_back({"steps", 0.5, 1.0, false});  // checks only; not for the wheeled robot
  return p;
}

TEST(SharedOsmTest, MonacoRoutesBetweenRealPlaces) {
  if (!std::filesystem::exists(MonacoPath())) {
    GTEST_SKIP() << MonacoPath() << " absent (shared test data); skipping";
  }
  auto map = LoadOsmFile(MonacoPath());
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  EXPECT_EQ(map->nodes.size(), 13739u);  // as the data README says
  EXPECT_EQ(map->ways.size(), 1944u);
  EXPECT_EQ(map->relations.size(), 77u);
  EXPECT_EQ(map->stats.deleted_objects, 0);

  auto places = PlaceIndex::Build(*map, {});
  ASSERT_TRUE(places.ok());
  auto casino = places->Resolve("casino de monte carlo");
  auto museum = places->Resolve(
      "Mus\xc3\xa9"
      "e Oc\xc3\xa9"
      "anographique");
  ASSERT_TRUE(casino.ok()) << casino.status().ToString();
  ASSERT_TRUE(museum.ok()) << museum.status().ToString();

  for (const bool city : {false, true}) {
    SCOPED_TRACE(city ? "city profile" : "default profile");
    auto graph = RouteGraph::Build(*map, city ? CityProfile() : RouteProfile{}, CentreOf(*map));
    ASSERT_TRUE(graph.ok()) << graph.status().ToString();
    EXPECT_GT(graph->component_sizes().size(), 1u) << "an extract has islands";
    auto router = Router::Create(*graph, {});
    ASSERT_TRUE(router.ok());
    auto a = router->Snap((*casino)->lat_deg, (*casino)->lon_deg);
    auto b = router->Snap((*museum)->lat_deg, (*museum)->lon_deg);
    ASSERT_TRUE(a.ok() && b.ok());
    NoRouteReason reason = NoRouteReason::kNone;
    auto route = router->FindRoute(*a, *b, Router::Search::kAStar, &reason);
    if (!city && !route.ok()) {
      // Without the big streets the two may lie in different components; say so.
      EXPECT_EQ(reason, NoRouteReason::kDifferentComponents) << route.status().ToString();
      continue;
    }
    ASSERT_TRUE(route.ok()) << route.status().ToString();
    // About 1 km apart as the crow flies; a walk is longer but not absurdly so.
    const double crow_m = GeodesicLowerBoundM((*casino)->lat_deg, (*casino)->lon_deg,
                                              (*museum)->lat_deg, (*museum)->lon_deg);
    EXPECT_GT(crow_m, 900.0);
    EXPECT_GT(route->length_m, crow_m);
    EXPECT_LT(route->length_m, 3.0 * crow_m);
    auto dijkstra = router->FindRoute(*a, *b, Router::Search::kDijkstra);
    ASSERT_TRUE(dijkstra.ok());
    EXPECT_NEAR(dijkstra->cost, route->cost, 1e-9 * route->cost);
    EXPECT_LT(route->settled_nodes, dijkstra->settled_nodes);
  }
}

}  // namespace
}  // namespace autopilot::mapping
