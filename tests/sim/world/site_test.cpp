#include "autopilot/sim/site.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "autopilot/mapping/osm_map.hpp"
#include "autopilot/mapping/route_graph.hpp"
#include "autopilot/mapping/router.hpp"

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
  // Any highway=* value may have a width (real maps tag their campus roads primary); a width is
  // range-checked, and a misspelt table is unknown, with a suggestion.
  auto widths = LoadSite(WriteTemp("site_widths.toml",
                                   "[origin]\nlat_deg = 1\nlon_deg = 2\n"
                                   "[way_width_m]\nprimary = 7\nbusway = 3.5\n"));
  ASSERT_TRUE(widths.ok()) << widths.status().ToString();
  EXPECT_DOUBLE_EQ(widths->way_width_m.at("primary"), 7.0);
  EXPECT_DOUBLE_EQ(widths->way_width_m.at("busway"), 3.5);
  EXPECT_DOUBLE_EQ(widths->way_width_m.at("motorway"), 0.0);  // the documented default table
  auto bad_width = LoadSite(WriteTemp("site_bad_width.toml",
                                      "[origin]\nlat_deg = 1\nlon_deg = 2\n"
                                      "[way_width_m]\nprimary = -7\n"));
  ASSERT_FALSE(bad_width.ok());
  EXPECT_NE(bad_width.status().message().find("way_width_m.primary"), std::string::npos);
  auto unknown = LoadSite(WriteTemp("site_unknown.toml",
                                    "[origin]\nlat_deg = 1\nlon_deg = 2\n"
                                    "[buildings]\nlevel_heigth_m = 3\n"));
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("did you mean 'buildings.level_height_m'"),
            std::string::npos)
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

// [route]: the site's profile over the defaults. A listed type is changed or added, `routable =
// false` removes one, surfaces add to the table; the rest stays as mapping::RouteProfile says.
TEST(SiteTest, TheSiteOwnsItsRouteProfile) {
  auto site = LoadSite(WriteTemp("site_route.toml",
                                 "[origin]\nlat_deg = 1\nlon_deg = 2\n"
                                 "[route]\nallow_private = false\n"
                                 "impassable_barriers = [\"gate\"]\n"
                                 "[route.highway.primary]\ncost_factor = 3.0\noneway = true\n"
                                 "[route.highway.footway]\nroutable = false\n"
                                 "[route.highway.service]\nspeed_mps = 1.0\n"
                                 "[route.surface_cost_factor]\ncobblestone = 1.4\ngravel = 2\n"));
  ASSERT_TRUE(site.ok()) << site.status().ToString();
  const mapping::RouteProfile& p = site->route;
  std::map<std::string, mapping::HighwayRule> rules;
  for (const auto& r : p.highways) rules[r.highway] = r;
  EXPECT_FALSE(p.allow_private);
  EXPECT_EQ(p.impassable_barriers, std::vector<std::string>{"gate"});
  ASSERT_EQ(rules.count("primary"), 1u);
  EXPECT_DOUBLE_EQ(rules.at("primary").cost_factor, 3.0);
  EXPECT_DOUBLE_EQ(rules.at("primary").speed_mps, 1.5);  // a new type's default speed
  EXPECT_TRUE(rules.at("primary").respect_oneway);
  EXPECT_EQ(rules.count("footway"), 0u);
  ASSERT_EQ(rules.count("service"), 1u);
  EXPECT_DOUBLE_EQ(rules.at("service").speed_mps, 1.0);
  EXPECT_DOUBLE_EQ(rules.at("service").cost_factor,
                   mapping::RouteProfile{}.highways[5].cost_factor);
  EXPECT_EQ(rules.count("path"), 1u);  // untouched defaults stay
  bool cobble = false;
  for (const auto& [surface, f] : p.surface_cost_factor) {
    if (surface == "cobblestone") cobble = f == 1.4;
    if (surface == "gravel") {
      EXPECT_DOUBLE_EQ(f, 2.0);
    }
  }
  EXPECT_TRUE(cobble);

  // Absent: exactly the defaults.
  auto plain = LoadSite(WriteTemp("site_plain.toml", "[origin]\nlat_deg = 1\nlon_deg = 2\n"));
  ASSERT_TRUE(plain.ok());
  ASSERT_EQ(plain->route.highways.size(), mapping::RouteProfile{}.highways.size());

  // Misspelt keys are rejected with file:line and a suggestion; out of range too.
  auto typo = LoadSite(WriteTemp("site_route_typo.toml",
                                 "[origin]\nlat_deg = 1\nlon_deg = 2\n"
                                 "[route.highway.primary]\ncost_factr = 3.0\n"
                                 "[route]\nalow_private = true\n"));
  ASSERT_FALSE(typo.ok());
  const std::string m = typo.status().message();
  EXPECT_NE(m.find("site_route_typo.toml:5: unknown key 'route.highway.primary.cost_factr' (did "
                   "you mean 'route.highway.primary.cost_factor'?)"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("did you mean 'route.allow_private'"), std::string::npos) << m;
  auto range = LoadSite(WriteTemp("site_route_range.toml",
                                  "[origin]\nlat_deg = 1\nlon_deg = 2\n"
                                  "[route.highway.primary]\ncost_factor = 0.5\n"));
  ASSERT_FALSE(range.ok());
  EXPECT_NE(range.status().message().find("route.highway.primary.cost_factor"), std::string::npos);
}

// A type the site excludes is never on a route: the bundled campus without its footways.
TEST(SiteTest, AnExcludedHighwayTypeIsNeverOnARoute) {
  const std::string campus = std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/campus.osm";
  auto site = LoadSite(
      WriteTemp("site_no_footway.toml", "[site]\nmap_file = \"" + campus +
                                            "\"\n[origin]\nlat_deg = 47.25\nlon_deg = 8.0\n"
                                            "[route.highway.footway]\nroutable = false\n"));
  ASSERT_TRUE(site.ok()) << site.status().ToString();
  auto map = mapping::LoadOsmFile(site->map_path);
  ASSERT_TRUE(map.ok());
  const mapping::GeoOrigin origin{site->origin.lat_deg, site->origin.lon_deg, 0.0};
  auto with = mapping::RouteGraph::Build(*map, mapping::RouteProfile{}, origin);
  auto without = mapping::RouteGraph::Build(*map, site->route, origin);
  ASSERT_TRUE(with.ok() && without.ok());
  auto a = mapping::Router::Create(*with, {});
  auto b = mapping::Router::Create(*without, {});
  ASSERT_TRUE(a.ok() && b.ok());
  const auto footways = [](const mapping::RouteGraph& g, const mapping::Route& r) {
    int n = 0;
    for (const std::int32_t e : r.edges) {
      const auto& rule =
          g.profile()
              .highways[static_cast<std::size_t>(g.edges()[static_cast<std::size_t>(e)].rule)];
      n += rule.highway == "footway" ? 1 : 0;
    }
    return n;
  };
  int default_footways = 0;
  int routes_without = 0;
  const auto& nodes = with->nodes();
  for (std::size_t i = 0; i + 7 < nodes.size(); i += 7) {
    const auto& s = nodes[i];
    const auto& t = nodes[nodes.size() - 1 - i];
    auto sa = a->Snap(s.lat_deg, s.lon_deg);
    auto ta = a->Snap(t.lat_deg, t.lon_deg);
    if (sa.ok() && ta.ok()) {
      if (auto r = a->FindRoute(*sa, *ta); r.ok()) default_footways += footways(*with, *r);
    }
    auto sb = b->Snap(s.lat_deg, s.lon_deg);
    auto tb = b->Snap(t.lat_deg, t.lon_deg);
    if (!sb.ok() || !tb.ok()) continue;
    auto r = b->FindRoute(*sb, *tb);
    if (!r.ok()) continue;
    ++routes_without;
    EXPECT_EQ(footways(*without, *r), 0);
  }
  EXPECT_GT(default_footways, 0);  // the default profile does use them
  EXPECT_GT(routes_without, 3);
}

}  // namespace
}  // namespace autopilot::sim
