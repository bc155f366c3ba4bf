// The built `autopilot places` / `autopilot route` binary: CLI wiring, the default campus map
// with its site origin, exit codes and the JSON on stdout. Label `system`: each start of the
// binary loads all its libraries (about 1 s here); the cases themselves are in
// route_tool_test.cpp.

#include <gtest/gtest.h>
#include <json/json.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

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

// A map whose only road is tagged primary (as real campuses tag theirs): the default profile
// has no routable way; the site's [route] makes the type routable, and its way width is
// accepted.
TEST(RouteCliTest, TheSitesRouteProfileDecidesWhatIsRoutable) {
  const std::string dir = ::testing::TempDir();
  std::filesystem::create_directories(dir + "/primary_map");  // no site.toml beside the map
  const std::string map = dir + "/primary_map/primary_only.osm";
  std::ofstream(map) << R"(<?xml version='1.0' encoding='UTF-8'?>
<osm version='0.6' generator='test'>
  <node id='1' lat='47.2500' lon='8.0000'><tag k='name' v='Gate'/></node>
  <node id='2' lat='47.2505' lon='8.0000'/>
  <node id='3' lat='47.2510' lon='8.0005'><tag k='name' v='Library'/></node>
  <way id='10'><nd ref='1'/><nd ref='2'/><nd ref='3'/><tag k='highway' v='primary'/></way>
</osm>
)";
  const std::string site = dir + "/primary_site.toml";
  std::ofstream(site) << "[site]\nmap_file = \"primary_map/primary_only.osm\"\n"
                      << "[origin]\nlat_deg = 47.25\nlon_deg = 8.0\n"
                      << "[way_width_m]\nprimary = 7.0\n"
                      << "[route.highway.primary]\ncost_factor = 3.0\noneway = true\n";
  const auto plain =
      testing::RunProgram({kBin, "route", "--map", map, "--from", "Gate", "--to", "Library"}, 30.0);
  EXPECT_NE(plain.exit_code, 0);
  EXPECT_NE(plain.err.find("no routable ways"), std::string::npos) << plain.err;
  const auto r = testing::RunProgram(
      {kBin, "route", "--map", map, "--site", site, "--from", "Gate", "--to", "Library", "--json"},
      30.0);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const Json::Value v = Parse(r.out);
  EXPECT_NEAR(v["length_m"].asDouble(), 122.8, 2.0) << r.out;
  // `site init` writes a site for that map whose profile routes it; `--site DIR` is its map.
  const std::string site_dir = dir + "/primary_site_dir";
  std::filesystem::remove_all(site_dir);
  const auto init =
      testing::RunProgram({kBin, "site", "init", "--map", map, "--out", site_dir}, 30.0);
  ASSERT_EQ(init.exit_code, 0) << init.out << init.err;
  EXPECT_NE(init.out.find("primary                 1  routable"), std::string::npos) << init.out;
  const auto via_dir = testing::RunProgram(
      {kBin, "route", "--site", site_dir, "--from", "Gate", "--to", "Library", "--json"}, 30.0);
  ASSERT_EQ(via_dir.exit_code, 0) << via_dir.out << via_dir.err;
  EXPECT_NEAR(Parse(via_dir.out)["length_m"].asDouble(), 122.8, 2.0);
  const auto twice =
      testing::RunProgram({kBin, "site", "init", "--map", map, "--out", site_dir}, 30.0);
  EXPECT_NE(twice.exit_code, 0);
  EXPECT_NE(twice.err.find("exists"), std::string::npos) << twice.err;
  // A misspelt key of [route] stops it with the file and line.
  const std::string typo = dir + "/primary_typo.toml";
  std::ofstream(typo) << "[site]\nmap_file = \"primary_map/primary_only.osm\"\n"
                      << "[origin]\nlat_deg = 47.25\nlon_deg = 8.0\n"
                      << "[route.highway.primary]\ncost_facter = 3.0\n";
  const auto bad = testing::RunProgram(
      {kBin, "route", "--map", map, "--site", typo, "--from", "Gate", "--to", "Library"}, 30.0);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("primary_typo.toml:7: unknown key 'route.highway.primary.cost_facter'"),
            std::string::npos)
      << bad.err;
}

// A lab's JOSM drawing of its campus (tests/data/osm_josm/josm_labels.osm): `site init` makes
// its primary roads routable, `places` names each label once, deleted objects never appear, and
// a delivery between two labels routes.
TEST(RouteCliTest, AJosmCampusBecomesASiteThatRoutesBetweenItsLabels) {
  const std::string map =
      std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/osm_josm/josm_labels.osm";
  const std::string site = ::testing::TempDir() + "/josm_labels_site";
  std::filesystem::remove_all(site);
  const auto init = testing::RunProgram({kBin, "site", "init", "--map", map, "--out", site}, 30.0);
  ASSERT_EQ(init.exit_code, 0) << init.out << init.err;
  EXPECT_NE(init.out.find("components: 1 "), std::string::npos) << init.out;
  const auto places = testing::RunProgram({kBin, "places", "--site", site, "--json"}, 30.0);
  ASSERT_EQ(places.exit_code, 0) << places.err;
  std::vector<std::string> named;
  const Json::Value listed = Parse(places.out);
  for (const auto& p : listed["places"]) {
    if (!p["name"].asString().empty()) named.push_back(p["name"].asString());
    if (p["name"].asString() == "Library") {
      EXPECT_EQ(p["named_by"].asString(), "building");
    }
  }
  EXPECT_EQ(named, (std::vector<std::string>{"Cafe", "HB4", "Library", "Main Gate", "Ring Road"}));
  EXPECT_EQ(places.out.find("Ghost"), std::string::npos);
  EXPECT_EQ(places.out.find("Deleted"), std::string::npos);
  const auto r = testing::RunProgram(
      {kBin, "route", "--site", site, "--from", "Main Gate", "--to", "Library", "--json"}, 30.0);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_GT(Parse(r.out)["length_m"].asDouble(), 100.0);
}

}  // namespace
}  // namespace autopilot
