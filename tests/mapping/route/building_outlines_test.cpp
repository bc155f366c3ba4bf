#include "autopilot/mapping/building_outlines.hpp"

#include <gtest/gtest.h>

#include "osm_snippet.hpp"

namespace autopilot::mapping {
namespace {

using testing::kPosTolM;
using testing::kSnippetOrigin;
using testing::SnippetNode;
using testing::SnippetWay;
using testing::SnippetXml;

TEST(BuildingOutlinesTest, BuildingWaysBecomeClosedRingsInTheSiteFrame) {
  const std::vector<SnippetNode> nodes = {
      {1, 10.0, 10.0, {}}, {2, 30.0, 10.0, {}}, {3, 30.0, 25.0, {}},
      {4, 10.0, 25.0, {}}, {5, -5.0, 0.0, {}},  {6, 5.0, 0.0, {}},
      {7, 50.0, 50.0, {}}, {8, 60.0, 50.0, {}}, {9, 60.0, 60.0, {}}};
  const std::vector<SnippetWay> ways = {
      {100, {1, 2, 3, 4, 1}, {{"building", "university"}, {"name", "Main"}}},
      {101, {5, 6}, {{"highway", "footway"}}},     // not a building
      {102, {7, 8, 9, 7}, {{"building", "no"}}},   // explicitly not
      {103, {7, 8, 9999}, {{"building", "yes"}}},  // a node the file lacks
  };
  auto map = ParseOsmXml(SnippetXml(nodes, ways), "snippet.osm");
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  const BuildingOutlines b = ExtractBuildingOutlines(*map, kSnippetOrigin);
  ASSERT_EQ(b.rings.size(), 1u);
  ASSERT_EQ(b.rings[0].size(), 4u);  // the closing node is not repeated
  EXPECT_NEAR(b.rings[0][0].x(), 10.0, kPosTolM);
  EXPECT_NEAR(b.rings[0][0].y(), 10.0, kPosTolM);
  EXPECT_NEAR(b.rings[0][2].x(), 30.0, kPosTolM);
  EXPECT_NEAR(b.rings[0][2].y(), 25.0, kPosTolM);
  EXPECT_EQ(b.skipped_ways, 1);
}

}  // namespace
}  // namespace autopilot::mapping
