// `autopilot places` / `autopilot route` through the functions the command file calls: exit
// codes, the JSON (parsed with jsoncpp), the PNG (decoded with OpenCV).

#include "autopilot/mapping/route_tool.hpp"

#include <gtest/gtest.h>
#include <json/json.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "osm_snippet.hpp"

namespace autopilot::mapping {
namespace {

struct ToolRun {
  int rc = -1;
  std::string out;
  std::string err;
};

RouteToolOptions CampusOptions() {
  RouteToolOptions o;
  o.map_path = testing::CampusMap();
  o.origin = testing::kCampusOrigin;
  return o;
}

ToolRun Route(const RouteToolOptions& o, const std::string& from, const std::string& to,
              bool json = true, const std::string& png = "") {
  std::ostringstream out, err;
  RouteRequest req;
  req.from = from;
  req.to = to;
  req.json = json;
  req.png_path = png;
  ToolRun r;
  r.rc = RunRouteTool(o, req, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

Json::Value Parse(const std::string& text) {
  Json::CharReaderBuilder b;
  Json::Value v;
  std::string errors;
  std::istringstream in(text);
  EXPECT_TRUE(Json::parseFromStream(b, in, &v, &errors)) << errors << "\n" << text.substr(0, 400);
  return v;
}

double ApproxDistanceM(double lat1, double lon1, double lat2, double lon2) {
  const double k = 3.14159265358979323846 / 180.0;
  const double dy = (lat2 - lat1) * k * 6371000.0;
  const double dx = (lon2 - lon1) * k * 6371000.0 * std::cos(lat1 * k);
  return std::hypot(dx, dy);
}

TEST(RouteToolTest, PlacesJson) {
  std::ostringstream out, err;
  ASSERT_EQ(RunPlacesTool(CampusOptions(), true, out, err), kToolExitOk) << err.str();
  const Json::Value v = Parse(out.str());
  ASSERT_TRUE(v.isObject());
  ASSERT_TRUE(v["places"].isArray());
  EXPECT_EQ(v["count"].asUInt(), v["places"].size());
  bool library = false;
  for (const Json::Value& p : v["places"]) {
    if (p["name"].asString() == "Hale Library") {
      library = true;
      EXPECT_EQ(p["osm"].asString(), "way/5030");
      EXPECT_EQ(p["label"].asString(), "amenity=library");
      EXPECT_TRUE(p["entrance"].asBool());
      EXPECT_NEAR(p["lat"].asDouble(), 47.25, 0.003);
    }
  }
  EXPECT_TRUE(library);
  std::ostringstream text, text_err;
  ASSERT_EQ(RunPlacesTool(CampusOptions(), false, text, text_err), kToolExitOk);
  EXPECT_NE(text.str().find("Hale Library  [amenity=library]  way/5030"), std::string::npos);
}

TEST(RouteToolTest, RouteJsonBetweenNamedPlaces) {
  const ToolRun r = Route(CampusOptions(), "Hale Library", "sports hall");
  ASSERT_EQ(r.rc, kToolExitOk) << r.err;
  EXPECT_TRUE(r.err.empty());
  const Json::Value v = Parse(r.out);
  ASSERT_TRUE(v.isObject());
  EXPECT_GT(v["length_m"].asDouble(), 50.0);
  EXPECT_GE(v["query_us"].asDouble(), 0.0);
  ASSERT_TRUE(v["osm_nodes"].isArray());
  EXPECT_GE(v["osm_nodes"].size(), 2u);
  EXPECT_EQ(v["from"]["place"].asString(), "Hale Library");
  EXPECT_EQ(v["to"]["place"].asString(), "Sports Hall");
  const Json::Value& wp = v["waypoints"];
  ASSERT_TRUE(wp.isArray());
  ASSERT_GE(wp.size(), 2u);
  EXPECT_EQ(wp.size(), v["waypoints_enu"].size());
  double along_m = 0.0;
  for (Json::ArrayIndex i = 1; i < wp.size(); ++i) {
    ASSERT_EQ(wp[i].size(), 2u);
    const double d = ApproxDistanceM(wp[i - 1][0].asDouble(), wp[i - 1][1].asDouble(),
                                     wp[i][0].asDouble(), wp[i][1].asDouble());
    EXPECT_LE(d, 0.31);
    along_m += d;
  }
  EXPECT_NEAR(along_m, v["length_m"].asDouble(), 0.005 * v["length_m"].asDouble());
  EXPECT_NEAR(wp[0][0].asDouble(), v["from"]["snapped"][0].asDouble(), 1e-7);
  EXPECT_NEAR(wp[wp.size() - 1][1].asDouble(), v["to"]["snapped"][1].asDouble(), 1e-7);
  // The same route as the library gives.
  auto map = LoadOsmFile(testing::CampusMap());
  ASSERT_TRUE(map.ok());
  auto graph = RouteGraph::Build(*map, {}, testing::kCampusOrigin);
  ASSERT_TRUE(graph.ok());
  auto router = Router::Create(*graph, {});
  ASSERT_TRUE(router.ok());
  auto direct = router->FindRoute(v["from"]["lat"].asDouble(), v["from"]["lon"].asDouble(),
                                  v["to"]["lat"].asDouble(), v["to"]["lon"].asDouble());
  ASSERT_TRUE(direct.ok());
  EXPECT_NEAR(v["length_m"].asDouble(), direct->length_m, 1e-3);
  ASSERT_EQ(v["osm_nodes"].size(), direct->osm_nodes.size());
  EXPECT_EQ(v["osm_nodes"][0].asInt64(), direct->osm_nodes.front());
}

TEST(RouteToolTest, CoordinatesAndText) {
  const ToolRun r = Route(CampusOptions(), "47.2490, 7.9990", "Bookends Cafe", false);
  ASSERT_EQ(r.rc, kToolExitOk) << r.err;
  EXPECT_NE(r.out.find("route 47.2490, 7.9990 -> Bookends Cafe (node/1153)"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find(" m, about "), std::string::npos);
}

TEST(RouteToolTest, UnknownPlaceExits2WithSuggestions) {
  const ToolRun r = Route(CampusOptions(), "Hale Libary", "Sports Hall");
  EXPECT_EQ(r.rc, kToolExitUnknownPlace);
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find("--from: unknown place 'Hale Libary'; did you mean: Hale Library"),
            std::string::npos)
      << r.err;
  const ToolRun bad = Route(CampusOptions(), "Hale Library", "95.0,8.0");
  EXPECT_EQ(bad.rc, kToolExitUnknownPlace);
  EXPECT_NE(bad.err.find("latitude must be in [-90, 90]"), std::string::npos) << bad.err;
}

TEST(RouteToolTest, NoRouteExits3WithTheReason) {
  const ToolRun far = Route(CampusOptions(), "Hale Library", "47.0,8.0");
  EXPECT_EQ(far.rc, kToolExitNoRoute);
  EXPECT_NE(far.err.find("goal: no route: the point is"), std::string::npos) << far.err;

  const auto path = std::filesystem::temp_directory_path() / "route_tool_islands.osm";
  {
    std::ofstream f(path);
    f << testing::SnippetXml(
        {{1, 0, 0, {{"name", "West Hut"}, {"amenity", "shelter"}}},
         {2, 50, 0, {}},
         {3, 200, 0, {}},
         {4, 250, 0, {{"name", "East Hut"}, {"amenity", "shelter"}}}},
        {{1, {1, 2}, {{"highway", "footway"}}}, {2, {3, 4}, {{"highway", "footway"}}}});
  }
  RouteToolOptions o;
  o.map_path = path.string();
  const ToolRun islands = Route(o, "West Hut", "East Hut");
  EXPECT_EQ(islands.rc, kToolExitNoRoute);
  EXPECT_NE(islands.err.find("different connected components"), std::string::npos) << islands.err;
  const ToolRun ok = Route(o, "West Hut", "47.0,8.0002");
  EXPECT_EQ(ok.rc, kToolExitOk) << ok.err;
  std::filesystem::remove(path);
}

TEST(RouteToolTest, BadMapExits1) {
  RouteToolOptions o;
  o.map_path = "/nonexistent/campus.osm";
  const ToolRun r = Route(o, "a", "b");
  EXPECT_EQ(r.rc, kToolExitError);
  EXPECT_NE(r.err.find("no such OSM file"), std::string::npos);
  std::ostringstream out, err;
  EXPECT_EQ(RunPlacesTool(o, true, out, err), kToolExitError);
}

TEST(RouteToolTest, PngShowsTheRoute) {
  const auto png = std::filesystem::temp_directory_path() / "route_tool_test.png";
  std::filesystem::remove(png);
  const ToolRun r = Route(CampusOptions(), "Main Gate", "Hale Library", false, png.string());
  ASSERT_EQ(r.rc, kToolExitOk) << r.err;
  const cv::Mat img = cv::imread(png.string(), cv::IMREAD_COLOR);
  std::filesystem::remove(png);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(std::max(img.cols, img.rows), 1600);
  int route_px = 0, start_px = 0, goal_px = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b c = img.at<cv::Vec3b>(y, x);
      if (c == cv::Vec3b(30, 30, 220)) ++route_px;
      if (c == cv::Vec3b(40, 170, 40)) ++start_px;
      if (c == cv::Vec3b(200, 60, 20)) ++goal_px;
    }
  }
  EXPECT_GT(route_px, 500);
  EXPECT_GT(start_px, 20);
  EXPECT_GT(goal_px, 20);
  const ToolRun bad =
      Route(CampusOptions(), "Main Gate", "Hale Library", false, "/nonexistent/dir/x.png");
  EXPECT_EQ(bad.rc, kToolExitError);
}

TEST(RouteToolTest, ParseLatLon) {
  EXPECT_EQ(ParseLatLon("47.25,8.0"), (std::pair<double, double>{47.25, 8.0}));
  EXPECT_EQ(ParseLatLon(" -33.5 , 151.2 "), (std::pair<double, double>{-33.5, 151.2}));
  EXPECT_FALSE(ParseLatLon("Hale Library"));
  EXPECT_FALSE(ParseLatLon("47.25"));
  EXPECT_FALSE(ParseLatLon("47.25,8.0,3"));
  EXPECT_FALSE(ParseLatLon("47.25,east"));
  EXPECT_FALSE(ParseLatLon("nan,8"));
}

}  // namespace
}  // namespace autopilot::mapping
