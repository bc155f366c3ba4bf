// The delivery-robot profile on hand-made snippets with known answers.

#include "autopilot/mapping/route_graph.hpp"

#include <gtest/gtest.h>

#include "osm_snippet.hpp"

namespace autopilot::mapping {
namespace {

using testing::kSnippetOrigin;
using testing::SnippetNode;
using testing::SnippetWay;
using testing::SnippetXml;

// Nodes 1..n every 10 m along x.
std::vector<SnippetNode> Line(int n) {
  std::vector<SnippetNode> nodes;
  for (int i = 1; i <= n; ++i) nodes.push_back({i, 10.0 * (i - 1), 0.0, {}});
  return nodes;
}

core::StatusOr<RouteGraph> Build(const std::vector<SnippetNode>& nodes,
                                 const std::vector<SnippetWay>& ways,
                                 const RouteProfile& profile = {}) {
  auto map = ParseOsmXml(SnippetXml(nodes, ways), "snippet.osm");
  if (!map.ok()) return map.status();
  return RouteGraph::Build(*map, profile, kSnippetOrigin);
}

std::vector<SnippetWay> TypeAndAccessWays() {
  return {
      {101, {1, 2}, {{"highway", "footway"}}},
      {102, {2, 3}, {{"highway", "steps"}}},
      {103, {3, 4}, {{"highway", "motorway"}}},
      {104, {4, 5}, {{"highway", "service"}}},
      {105, {5, 6}, {{"highway", "residential"}, {"access", "no"}}},
      {106, {6, 7}, {{"highway", "footway"}, {"access", "no"}, {"foot", "yes"}}},
      {107, {7, 8}, {{"highway", "service"}, {"access", "private"}}},
      {108, {8, 9}, {{"highway", "path"}, {"foot", "use_sidepath"}}},
      {109, {9, 10}, {{"highway", "service"}, {"access", "delivery"}}},
      {110, {10, 11}, {{"building", "yes"}}},
  };
}

bool HasEdge(const RouteGraph& g, std::int64_t a, std::int64_t b) {
  return g.EdgeBetween(a, b) >= 0;
}

TEST(RouteGraphTest, HighwayTypesAndAccessTags) {
  auto g = Build(Line(11), TypeAndAccessWays());
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_TRUE(HasEdge(*g, 1, 2));   // footway
  EXPECT_FALSE(HasEdge(*g, 2, 3));  // steps: not in the profile
  EXPECT_FALSE(HasEdge(*g, 3, 4));  // motorway
  EXPECT_TRUE(HasEdge(*g, 4, 5));   // service
  EXPECT_FALSE(HasEdge(*g, 5, 6));  // access=no
  EXPECT_TRUE(HasEdge(*g, 6, 7));   // access=no but foot=yes: the specific key decides
  EXPECT_TRUE(HasEdge(*g, 7, 8));   // access=private, allowed on campus by default
  EXPECT_FALSE(HasEdge(*g, 8, 9));  // foot=use_sidepath
  EXPECT_TRUE(HasEdge(*g, 9, 10));  // access=delivery
  EXPECT_EQ(g->edges().size(), 5u);
  EXPECT_EQ(g->stats().highway_ways, 9);
  EXPECT_EQ(g->stats().excluded_type_ways, 2);
  EXPECT_EQ(g->stats().excluded_access_ways, 2);
  EXPECT_EQ(g->NodeOfOsmId(11), -1);  // only on the building

  RouteProfile strict;
  strict.allow_private = false;
  auto s = Build(Line(11), TypeAndAccessWays(), strict);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_FALSE(HasEdge(*s, 7, 8));
  EXPECT_EQ(s->stats().excluded_access_ways, 3);

  RouteProfile with_steps;
  with_steps.highways.push_back({"steps", 0.5, 3.0, false});
  auto st = Build(Line(11), TypeAndAccessWays(), with_steps);
  ASSERT_TRUE(st.ok()) << st.status().ToString();
  EXPECT_TRUE(HasEdge(*st, 2, 3));
}

TEST(RouteGraphTest, BarriersAndNodeAccess) {
  std::vector<SnippetNode> nodes = Line(9);
  nodes[1].tags = {{"barrier", "fence"}};                                         // node 2
  nodes[3].tags = {{"barrier", "gate"}, {"access", "private"}, {"foot", "yes"}};  // node 4
  nodes[5].tags = {{"barrier", "gate"}, {"access", "no"}};                        // node 6
  nodes[7].tags = {{"barrier", "bollard"}};                                       // node 8
  auto g = Build(nodes, {{1, {1, 2, 3, 4, 5, 6, 7, 8, 9}, {{"highway", "service"}}}});
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->NodeOfOsmId(2), -1);
  EXPECT_FALSE(HasEdge(*g, 1, 2));
  EXPECT_TRUE(HasEdge(*g, 3, 4));  // the gate lets pedestrians (and the robot) through
  EXPECT_TRUE(HasEdge(*g, 4, 5));
  EXPECT_EQ(g->NodeOfOsmId(6), -1);
  EXPECT_TRUE(HasEdge(*g, 7, 8));  // a bollard stops cars, not the robot
  EXPECT_TRUE(HasEdge(*g, 8, 9));
  EXPECT_EQ(g->stats().impassable_nodes, 2);
  EXPECT_EQ(g->component_sizes(), (std::vector<std::int32_t>{3, 3}));
}

struct OnewayCase {
  const char* name;
  OsmTags tags;
  bool forward;
  bool backward;
};

class OnewayTest : public ::testing::TestWithParam<OnewayCase> {};

TEST_P(OnewayTest, DirectionsFollowTheRules) {
  const OnewayCase& c = GetParam();
  auto g = Build(Line(2), {{1, {1, 2}, c.tags}});
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  ASSERT_EQ(g->edges().size(), 1u);
  const GraphEdge& e = g->edges()[0];
  EXPECT_EQ(g->nodes()[static_cast<std::size_t>(e.from)].osm_id, 1);
  EXPECT_EQ(e.forward, c.forward);
  EXPECT_EQ(e.backward, c.backward);
  EXPECT_EQ(g->OutArcs(e.from).size(), c.forward ? 1u : 0u);
  EXPECT_EQ(g->OutArcs(e.to).size(), c.backward ? 1u : 0u);
  EXPECT_EQ(g->stats().oneway_edges, c.forward != c.backward ? 1 : 0);
}

INSTANTIATE_TEST_SUITE_P(
    Rules, OnewayTest,
    ::testing::Values(
        OnewayCase{"service_yes", {{"highway", "service"}, {"oneway", "yes"}}, true, false},
        OnewayCase{"service_minus_one", {{"highway", "service"}, {"oneway", "-1"}}, false, true},
        OnewayCase{"service_no", {{"highway", "service"}, {"oneway", "no"}}, true, true},
        OnewayCase{
            "service_reversible", {{"highway", "service"}, {"oneway", "reversible"}}, true, true},
        OnewayCase{
            "roundabout", {{"highway", "residential"}, {"junction", "roundabout"}}, true, false},
        OnewayCase{"roundabout_oneway_no",
                   {{"highway", "residential"}, {"junction", "roundabout"}, {"oneway", "no"}},
                   true,
                   true},
        OnewayCase{"footway_yes_ignored", {{"highway", "footway"}, {"oneway", "yes"}}, true, true},
        OnewayCase{
            "footway_oneway_foot", {{"highway", "footway"}, {"oneway:foot", "yes"}}, true, false},
        OnewayCase{
            "cycleway_yes_ignored", {{"highway", "cycleway"}, {"oneway", "yes"}}, true, true}),
    [](const ::testing::TestParamInfo<OnewayCase>& p) { return std::string(p.param.name); });

TEST(RouteGraphTest, OnewayRuleIsConfigurablePerType) {
  RouteProfile p;
  for (HighwayRule& r : p.highways) {
    if (r.highway == "footway") r.respect_oneway = true;
  }
  auto g = Build(Line(2), {{1, {1, 2}, {{"highway", "footway"}, {"oneway", "yes"}}}}, p);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_TRUE(g->edges()[0].forward);
  EXPECT_FALSE(g->edges()[0].backward);
}

TEST(RouteGraphTest, LengthsAndCostFactors) {
  std::vector<SnippetNode> nodes = {{1, 0, 0, {}}, {2, 100, 0, {}}, {3, 100, 50, {}}};
  auto g = Build(nodes, {{1, {1, 2}, {{"highway", "footway"}}},
                         {2, {2, 3}, {{"highway", "path"}, {"surface", "gravel"}}}});
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  const GraphEdge& a = g->edges()[static_cast<std::size_t>(g->EdgeBetween(1, 2))];
  const GraphEdge& b = g->edges()[static_cast<std::size_t>(g->EdgeBetween(2, 3))];
  EXPECT_NEAR(a.length_m, 100.0, testing::kPosTolM);  // geodesic vs the local tangent plane
  EXPECT_DOUBLE_EQ(a.cost, a.length_m);               // footway factor 1
  EXPECT_NEAR(b.length_m, 50.0, testing::kPosTolM);
  EXPECT_DOUBLE_EQ(b.cost, b.length_m * 1.2 * 1.3);  // path 1.2 x gravel 1.3
  EXPECT_DOUBLE_EQ(b.speed_mps, 1.0);
  const GraphNode& n2 = g->nodes()[static_cast<std::size_t>(g->NodeOfOsmId(2))];
  EXPECT_NEAR(n2.x_m, 100.0, testing::kPosTolM);
  EXPECT_NEAR(n2.y_m, 0.0, testing::kPosTolM);
}

TEST(RouteGraphTest, MissingNodeCutsTheWayAndComponentsAreCounted) {
  std::vector<SnippetNode> nodes = Line(6);
  auto g = Build(nodes, {{1, {1, 99, 2, 3}, {{"highway", "footway"}}},
                         {2, {4, 5, 6}, {{"highway", "footway"}}},
                         {3, {3, 3, 3}, {{"highway", "footway"}}}});
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->NodeOfOsmId(1), -1);
  EXPECT_TRUE(HasEdge(*g, 2, 3));
  EXPECT_EQ(g->stats().skipped_missing_refs, 1);
  EXPECT_EQ(g->edges().size(), 3u);  // 2-3, 4-5, 5-6; 3-3 has no length
  EXPECT_EQ(g->component_sizes(), (std::vector<std::int32_t>{3, 2}));
  EXPECT_EQ(g->nodes()[static_cast<std::size_t>(g->NodeOfOsmId(5))].component, 0);
  EXPECT_EQ(g->nodes()[static_cast<std::size_t>(g->NodeOfOsmId(2))].component, 1);
}

TEST(RouteGraphTest, NothingRoutableIsAnError) {
  auto g = Build(Line(3), {{1, {1, 2, 3}, {{"highway", "steps"}}}});
  ASSERT_FALSE(g.ok());
  EXPECT_EQ(g.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(g.status().message().find("no routable ways"), std::string::npos);
  EXPECT_NE(g.status().message().find("1 of excluded types"), std::string::npos);
}

TEST(RouteGraphTest, ProfileValidation) {
  RouteProfile p;
  EXPECT_TRUE(p.Validate().ok());
  p.highways[0].cost_factor = 0.5;  // would break the A* lower bound
  EXPECT_FALSE(p.Validate().ok());
  p = RouteProfile{};
  p.highways.push_back(p.highways[0]);
  EXPECT_NE(p.Validate().message().find("twice"), std::string::npos);
  p = RouteProfile{};
  p.highways[1].speed_mps = 0.0;
  EXPECT_FALSE(p.Validate().ok());
  p = RouteProfile{};
  p.surface_cost_factor.push_back({"ice", 0.9});
  EXPECT_FALSE(p.Validate().ok());
}

}  // namespace
}  // namespace autopilot::mapping
