#include "autopilot/sim/site.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

namespace autopilot::sim {
namespace {

std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

TEST(SiteTest, LoadsTheCampusSite) {
  auto site = LoadSite(std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/site.toml");
  ASSERT_TRUE(site.ok()) << site.status().ToString();
  EXPECT_EQ(site->name, "campus");
  EXPECT_EQ(site->map_path, std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/campus.osm");
  EXPECT_DOUBLE_EQ(site->origin.lat_deg, 47.25);
  EXPECT_DOUBLE_EQ(site->origin.lon_deg, 8.0);
  EXPECT_DOUBLE_EQ(site->origin.alt_m, 480.0);
  EXPECT_DOUBLE_EQ(site->way_width_m.at("service"), 4.0);
  EXPECT_DOUBLE_EQ(site->way_width_m.at("steps"), 0.0);
  EXPECT_EQ(site->parked_cars, 24);
  EXPECT_EQ(site->pedestrians, 16);
}

TEST(SiteTest, KeepsDefaultsAndResolvesTheMapBesideTheFile) {
  const std::string path = WriteTemp("site_min.toml",
                                     "[origin]\nlat_deg = 1.5\nlon_deg = -2\n[site]\n"
                                     "map_file = \"m.osm\"\n");
  auto site = LoadSite(path);
  ASSERT_TRUE(site.ok()) << site.status().ToString();
  EXPECT_EQ(site->map_path, ::testing::TempDir() + "m.osm");
  EXPECT_DOUBLE_EQ(site->origin.lon_deg, -2.0);
  EXPECT_DOUBLE_EQ(site->way_width_m.at("residential"), DefaultWayWidthsM().at("residential"));
}

TEST(SiteTest, RejectsUnknownKeysBadValuesAndAMissingOrigin) {
  auto unknown = LoadSite(WriteTemp("site_unknown.toml",
                                    "[origin]\nlat_deg = 1\nlon_deg = 2\n"
                                    "[way_width_m]\nmotorway = 9\n"));
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("way_width_m.motorway"), std::string::npos)
      << unknown.status().message();

  auto range = LoadSite(
      WriteTemp("site_range.toml", "[origin]\nlat_deg = 91\nlon_deg = 2\n[sim]\nbins = -1\n"));
  ASSERT_FALSE(range.ok());
  EXPECT_NE(range.status().message().find("origin.lat_deg"), std::string::npos);
  EXPECT_NE(range.status().message().find("sim.bins"), std::string::npos);

  auto missing = LoadSite(WriteTemp("site_missing.toml", "[sim]\nbins = 3\n"));
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("origin.lat_deg"), std::string::npos);

  EXPECT_EQ(LoadSite("/nonexistent/site.toml").status().code(), core::StatusCode::kNotFound);
}

}  // namespace
}  // namespace autopilot::sim
