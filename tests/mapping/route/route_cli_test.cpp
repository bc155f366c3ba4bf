// The built `autopilot places` / `autopilot route` binary: CLI wiring, the default campus map
// with its site origin, exit codes and the JSON on stdout. Label `system`: each start of the
// binary loads all its libraries (about 1 s here); the cases themselves are in
// route_tool_test.cpp.

#include <gtest/gtest.h>
#include <json/json.h>

#include <sstream>

#include "subprocess.hpp"

namespace autopilot {
namespace {

const std::string kBin = AUTOPILOT_BIN;

Json::Value Parse(const std::string& text) {
  Json::CharReaderBuilder b;
  Json::Value v;
  std::string errors;
  std::istringstream in(text);
  EXPECT_TRUE(Json::parseFromStream(b, in, &v, &errors)) << errors;
  return v;
}

TEST(RouteCliTest, RouteOnTheDefaultCampusMap) {
  const auto r = testing::RunProgram(
      {kBin, "route", "--from", "Hale Library", "--to", "Sports Hall", "--json"}, 30.0);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json::Value v = Parse(r.out);
  EXPECT_GT(v["length_m"].asDouble(), 50.0);
  EXPECT_GE(v["waypoints"].size(), 2u);
  EXPECT_GE(v["osm_nodes"].size(), 2u);
  EXPECT_TRUE(v["query_us"].isNumeric());
  // The ENU origin comes from maps/campus/site.toml.
  EXPECT_DOUBLE_EQ(v["origin"][0].asDouble(), 47.25);
  EXPECT_DOUBLE_EQ(v["origin"][1].asDouble(), 8.0);
  EXPECT_DOUBLE_EQ(v["origin"][2].asDouble(), 480.0);
}

TEST(RouteCliTest, ExitCodes) {
  const auto unknown =
      testing::RunProgram({kBin, "route", "--from", "Hale Libary", "--to", "Sports Hall"}, 30.0);
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("did you mean: Hale Library"), std::string::npos) << unknown.err;
  EXPECT_TRUE(unknown.out.empty());

  const auto none =
      testing::RunProgram({kBin, "route", "--from", "Hale Library", "--to", "47.0,8.0"}, 30.0);
  EXPECT_EQ(none.exit_code, 3);
  EXPECT_NE(none.err.find("no route"), std::string::npos) << none.err;
}

TEST(RouteCliTest, PlacesJson) {
  const std::string josm = std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/osm_josm/josm_edit.osm";
  const auto r = testing::RunProgram({kBin, "places", "--map", josm, "--json"}, 30.0);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json::Value v = Parse(r.out);
  std::vector<std::string> names;
  for (const Json::Value& p : v["places"]) names.push_back(p["name"].asString());
  EXPECT_EQ(names, (std::vector<std::string>{"Annex", "Corner Cafe", "South Walk", ""}));
}

}  // namespace
}  // namespace autopilot
