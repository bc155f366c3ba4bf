// Named destinations: the campus's places, anchors, case-insensitive search, suggestions.

#include "autopilot/mapping/places.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>

#include "osm_snippet.hpp"

namespace autopilot::mapping {
namespace {

class CampusPlacesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto map = LoadOsmFile(testing::CampusMap());
    ASSERT_TRUE(map.ok()) << map.status().ToString();
    map_ = std::move(*map);
    auto index = PlaceIndex::Build(map_, {});
    ASSERT_TRUE(index.ok()) << index.status().ToString();
    index_ = std::make_unique<PlaceIndex>(std::move(*index));
  }
  OsmMap map_;
  std::unique_ptr<PlaceIndex> index_;
};

TEST_F(CampusPlacesTest, EveryNamedPlaceOfTheMapIsThere) {
  // maps/campus/README.md lists these.
  const char* names[] = {"Main Building",
                         "Hale Library",
                         "Bookends Cafe",
                         "Refectory",
                         "Lecture Hall Centre",
                         "Physics Building",
                         "Computer Science Building",
                         "Chemistry Laboratories",
                         "Birch House",
                         "Alder House",
                         "Sports Hall",
                         "Student Health Centre",
                         "Estates Depot",
                         "Gatehouse",
                         "Main Gate",
                         "Car Park West",
                         "Dormitory Car Park",
                         "Central Green",
                         "Playing Field",
                         "Fernbrook University",
                         "Fernbrook Campus"};
  for (const char* n : names) EXPECT_EQ(index_->Find(n).size(), 1u) << n;
  // Named streets and paths are places too.
  EXPECT_EQ(index_->Find("Meadow Lane").size(), 1u);
  EXPECT_EQ(index_->Find("Woodland Path").front()->label, "highway=path");
  // A roundabout is a closed way but a line: its anchor lies on it, 15 m from its centre.
  const Place* circle = index_->Find("Campus Circle").front();
  double lat_sum = 0.0, lon_sum = 0.0;
  int ring = 0;
  for (const OsmWay& w : map_.ways) {
    if (w.id != 5003) continue;
    for (std::size_t i = 0; i + 1 < w.node_ids.size(); ++i, ++ring) {
      lat_sum += map_.FindNode(w.node_ids[i])->lat_deg;
      lon_sum += map_.FindNode(w.node_ids[i])->lon_deg;
    }
  }
  ASSERT_GT(ring, 3);
  const double north_m = (circle->lat_deg - lat_sum / ring) * 111200.0;
  const double east_m = (circle->lon_deg - lon_sum / ring) * 111200.0 * std::cos(47.25 * 0.01745);
  EXPECT_NEAR(std::hypot(north_m, east_m), 15.0, 1.0);
  // Unnamed but labelled objects are listed (the bicycle parking, entrances, ...).
  const auto& all = index_->places();
  EXPECT_TRUE(std::any_of(all.begin(), all.end(), [](const Place& p) {
    return p.name.empty() && p.label == "amenity=bicycle_parking";
  }));
  // Named first, sorted by name.
  auto first_unnamed =
      std::find_if(all.begin(), all.end(), [](const Place& p) { return p.name.empty(); });
  EXPECT_TRUE(std::is_sorted(all.begin(), first_unnamed,
                             [](const Place& a, const Place& b) { return a.name < b.name; }));
  EXPECT_TRUE(std::all_of(first_unnamed, all.end(), [](const Place& p) { return p.name.empty(); }));
}

TEST_F(CampusPlacesTest, AreasAnchorAtTheirMainEntrance) {
  const Place* lib = index_->Find("Hale Library").front();
  EXPECT_EQ(lib->osm_type, OsmType::kWay);
  EXPECT_EQ(lib->osm_id, 5030);
  EXPECT_EQ(lib->label, "amenity=library");
  ASSERT_TRUE(lib->at_entrance);
  // The anchor is one of the outline's nodes, tagged entrance=main.
  const OsmWay* way = nullptr;
  for (const OsmWay& w : map_.ways) {
    if (w.id == 5030) way = &w;
  }
  ASSERT_NE(way, nullptr);
  bool found = false;
  for (std::int64_t id : way->node_ids) {
    const OsmNode* n = map_.FindNode(id);
    if (n != nullptr && n->lat_deg == lib->lat_deg && n->lon_deg == lib->lon_deg) {
      found = true;
      ASSERT_NE(FindTag(n->tags, "entrance"), nullptr);
      EXPECT_EQ(*FindTag(n->tags, "entrance"), "main");
    }
  }
  EXPECT_TRUE(found);
  // A park has no entrance: its centroid, inside its outline's bounding box.
  const Place* green = index_->Find("Central Green").front();
  EXPECT_FALSE(green->at_entrance);
}

TEST_F(CampusPlacesTest, CaseInsensitiveAndById) {
  EXPECT_EQ(index_->Find("hale library").front()->osm_id, 5030);
  EXPECT_EQ(index_->Find("  HALE   Library ").front()->osm_id, 5030);
  EXPECT_EQ(index_->Find("way/5030").front()->name, "Hale Library");
  EXPECT_EQ(index_->Find("node/1153").front()->name, "Bookends Cafe");
  EXPECT_TRUE(index_->Find("").empty());
  EXPECT_TRUE(index_->Find("Library").empty()) << "no partial matches";
}

TEST_F(CampusPlacesTest, UnknownNamesGetCloseMatches) {
  const auto s = index_->Suggest("Hale Libary");
  ASSERT_FALSE(s.empty());
  EXPECT_EQ(s.front(), "Hale Library");
  EXPECT_EQ(index_->Suggest("sports hal").front(), "Sports Hall");
  const auto lib = index_->Suggest("library");  // a part of a name
  EXPECT_NE(std::find(lib.begin(), lib.end(), "Hale Library"), lib.end());
  EXPECT_LE(index_->Suggest("House").size(), 5u);
  auto r = index_->Resolve("Hale Libary");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), core::StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("unknown place 'Hale Libary'; did you mean: Hale Library"),
            std::string::npos)
      << r.status().message();
  auto none = index_->Resolve("Zzyzx Qwv");
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("no close match"), std::string::npos);
}

TEST(PlacesTest, JosmDeletedPlacesAreGone) {
  auto map = LoadOsmFile(testing::SourceDir() + "/tests/data/osm_josm/josm_edit.osm");
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  auto index = PlaceIndex::Build(*map, {});
  ASSERT_TRUE(index.ok());
  EXPECT_EQ(index->Find("Corner Cafe").size(), 1u);
  EXPECT_TRUE(index->Find("Ghost Kiosk").empty());
  EXPECT_TRUE(index->Find("Ghost Campus").empty());
  EXPECT_TRUE(index->Find("Hidden Bench").empty());
  EXPECT_TRUE(index->Find("Deleted Shortcut").empty());
  const auto annex = index->Find("annex");
  ASSERT_EQ(annex.size(), 1u);
  EXPECT_TRUE(annex.front()->at_entrance);
  EXPECT_DOUBLE_EQ(annex.front()->lat_deg, 47.001);
  EXPECT_DOUBLE_EQ(annex.front()->lon_deg, 8.0);
}

TEST(PlacesTest, AliasesRefsRelationsAndDuplicates) {
  using testing::SnippetXml;
  std::string xml = SnippetXml(
      {{1, 0, 0, {{"name", "Kiosk"}, {"shop", "kiosk"}}},
       {2, 100, 0, {{"name", "Kiosk"}, {"shop", "kiosk"}}},
       {3, 0, 50, {{"ref", "B12"}, {"entrance", "yes"}}},
       {4, 20, 50, {{"name", "Old Mill"}, {"alt_name", "The Mill"}, {"name:de", "Alte Muehle"}}},
       {5, 0, 100, {}},
       {6, 40, 100, {}},
       {7, 40, 140, {}},
       {8, 0, 140, {}}},
      {{10, {5, 6, 7, 8, 5}, {}}});
  // A multipolygon relation with a name, on the way 10.
  xml.replace(xml.rfind("</osm>"), 6,
              "<relation id='30'><member type='way' ref='10' role='outer'/>"
              "<tag k='type' v='multipolygon'/><tag k='name' v='Quad'/>"
              "<tag k='leisure' v='park'/></relation></osm>");
  auto map = ParseOsmXml(xml, "aliases.osm");
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  auto index = PlaceIndex::Build(*map, {});
  ASSERT_TRUE(index.ok());
  EXPECT_EQ(index->Find("kiosk").size(), 2u);
  EXPECT_EQ(index->Find("kiosk").front()->osm_id, 1);  // ties: lowest id first
  EXPECT_EQ(index->Find("b12").front()->label, "entrance=yes");
  EXPECT_EQ(index->Find("the mill").front()->osm_id, 4);
  EXPECT_EQ(index->Find("alte muehle").front()->osm_id, 4);
  const auto quad = index->Find("quad");
  ASSERT_EQ(quad.size(), 1u);
  EXPECT_EQ(quad.front()->osm_type, OsmType::kRelation);
  double lat = 0.0, lon = 0.0;
  testing::SnippetLatLon(20.0, 120.0, &lat, &lon);  // mean of the ring's 4 corners
  EXPECT_NEAR(quad.front()->lat_deg, lat, 1e-6);
  EXPECT_NEAR(quad.front()->lon_deg, lon, 1e-6);
}

// A JOSM drawing's labels: building=<Label> names a place (an OSM value such as
// building=university does not); the same label drawn a few metres apart is one place; deleted
// objects never appear; named_by says which rule named each.
TEST(PlacesTest, LabelsNameOncePlacesAndDeletedOnesAreGone) {
  auto map =
      LoadOsmFile(std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/osm_josm/josm_labels.osm");
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  auto index = PlaceIndex::Build(*map, {});
  ASSERT_TRUE(index.ok());
  std::map<std::string, std::string> named;  // name -> named_by
  int unnamed = 0;
  for (const Place& p : index->places()) {
    if (p.name.empty()) {
      ++unnamed;
      continue;
    }
    EXPECT_EQ(named.count(p.name), 0u) << p.name << " twice";
    named[p.name] = p.named_by;
  }
  EXPECT_EQ(named, (std::map<std::string, std::string>{{"Cafe", "name"},
                                                       {"HB4", "building"},
                                                       {"Library", "building"},
                                                       {"Main Gate", "building"},
                                                       {"Ring Road", "name"}}));
  EXPECT_EQ(unnamed, 1);  // building=university
  EXPECT_FALSE(index->Resolve("Ghost Hall").ok());
  // The kept Library is the lowest id of the three (the first drawn); found by its label.
  auto library = index->Resolve("library");
  ASSERT_TRUE(library.ok());
  EXPECT_EQ((*library)->osm_id, -14);
  // Merging off: each drawing is a place of its own.
  PlaceIndex::Options all;
  all.label_merge_radius_m = 0.0;
  EXPECT_EQ(PlaceIndex::Build(*map, all)->Find("Library").size(), 3u);
}

TEST(PlacesTest, EditDistanceAndFolding) {
  EXPECT_EQ(EditDistance("kitten", "sitting"), 3);
  EXPECT_EQ(EditDistance("", "abc"), 3);
  EXPECT_EQ(EditDistance("abc", "abc"), 0);
  EXPECT_EQ(FoldName("  Hale\t LIBRARY "), "hale library");
  EXPECT_EQ(FoldName("Caf\xc3\xa9"), "caf\xc3\xa9");  // non-ASCII bytes unchanged
}

TEST(PlacesTest, OptionsValidate) {
  PlaceIndex::Options o;
  EXPECT_TRUE(o.Validate().ok());
  o.max_suggestions = 0;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace autopilot::mapping
