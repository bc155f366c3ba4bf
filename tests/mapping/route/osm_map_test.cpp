// Loading OSM files: JOSM edits, quote styles, Overpass exports, PBF, and malformed input.

#include "autopilot/mapping/osm_map.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <osmium/handler.hpp>
#include <osmium/io/any_input.hpp>
#include <osmium/io/any_output.hpp>
#include <random>
#include <sstream>

#include "osm_snippet.hpp"

namespace autopilot::mapping {
namespace {

using testing::SourceDir;

std::string JosmFile() { return SourceDir() + "/tests/data/osm_josm/josm_edit.osm"; }

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool HasNode(const OsmMap& m, std::int64_t id) { return m.FindNode(id) != nullptr; }
bool HasWay(const OsmMap& m, std::int64_t id) {
  return std::any_of(m.ways.begin(), m.ways.end(), [&](const OsmWay& w) { return w.id == id; });
}

void ExpectJosmContent(const OsmMap& m) {
  EXPECT_TRUE(HasNode(m, -1));
  EXPECT_TRUE(HasNode(m, 4));
  EXPECT_TRUE(HasNode(m, -6));
  EXPECT_FALSE(HasNode(m, -5)) << "action=delete";
  EXPECT_FALSE(HasNode(m, -7)) << "action=delete";
  EXPECT_FALSE(HasNode(m, -12)) << "action=delete";
  EXPECT_FALSE(HasNode(m, 8)) << "visible=false";
  EXPECT_TRUE(HasWay(m, -100));
  EXPECT_TRUE(HasWay(m, -101));
  EXPECT_TRUE(HasWay(m, -103));
  EXPECT_FALSE(HasWay(m, -102));
  EXPECT_FALSE(HasWay(m, -104));
  EXPECT_TRUE(m.relations.empty());
  EXPECT_EQ(m.nodes.size(), 8u);
  EXPECT_EQ(m.ways.size(), 3u);
  EXPECT_EQ(m.stats.deleted_objects, 7);
  EXPECT_EQ(m.stats.modified_objects, 6);
  EXPECT_EQ(m.stats.missing_node_refs, 0);
  const OsmNode* entrance = m.FindNode(4);
  ASSERT_NE(entrance, nullptr);
  EXPECT_DOUBLE_EQ(entrance->lat_deg, 47.001);
  EXPECT_DOUBLE_EQ(entrance->lon_deg, 8.0);
  ASSERT_NE(FindTag(entrance->tags, "entrance"), nullptr);
  EXPECT_EQ(*FindTag(entrance->tags, "entrance"), "main");
}

TEST(OsmMapTest, JosmFileDropsDeletedObjectsAndKeepsNegativeIds) {
  auto m = LoadOsmFile(JosmFile());
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ExpectJosmContent(*m);
}

TEST(OsmMapTest, DoubleQuotesReadTheSame) {
  std::string xml = ReadText(JosmFile());
  ASSERT_FALSE(xml.empty());
  std::replace(xml.begin(), xml.end(), '\'', '"');
  auto m = ParseOsmXml(xml, "double_quoted.osm");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ExpectJosmContent(*m);
}

TEST(OsmMapTest, OverpassExportWithNoteAndMeta) {
  const std::string xml =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<osm version=\"0.6\" generator=\"Overpass API 0.7.62\">\n"
      "<note>The data included in this document is from www.openstreetmap.org.</note>\n"
      "<meta osm_base=\"2024-05-01T10:00:00Z\"/>\n"
      "  <node id=\"11\" lat=\"47.1\" lon=\"8.1\" version=\"2\" timestamp=\"2020-01-01T00:00:00Z\""
      " changeset=\"5\" uid=\"7\" user=\"someone\"/>\n"
      "  <node id=\"12\" lat=\"47.1001\" lon=\"8.1\"/>\n"
      "  <way id=\"21\"><nd ref=\"11\"/><nd ref=\"12\"/><nd ref=\"13\"/>"
      "<tag k=\"highway\" v=\"footway\"/></way>\n"
      "</osm>\n";
  auto m = ParseOsmXml(xml, "overpass.osm");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->nodes.size(), 2u);
  ASSERT_EQ(m->ways.size(), 1u);
  EXPECT_EQ(m->ways[0].node_ids.size(), 3u);
  EXPECT_EQ(m->stats.missing_node_refs, 1);  // an Overpass query cut at its bounding box
  EXPECT_DOUBLE_EQ(m->min_lat_deg, 47.1);
  EXPECT_DOUBLE_EQ(m->max_lat_deg, 47.1001);
}

TEST(OsmMapTest, InvalidLocationIsDroppedAndCounted) {
  auto m = ParseOsmXml(
      "<osm version='0.6'><node id='1' lat='95.0' lon='8'/><node id='2' lat='47' lon='8'/></osm>",
      "bad_lat.osm");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->nodes.size(), 1u);
  EXPECT_EQ(m->stats.invalid_locations, 1);
}

struct Malformed {
  const char* name;
  const char* xml;
  const char* expect;  // a piece of the message
};

class MalformedXmlTest : public ::testing::TestWithParam<Malformed> {};

TEST_P(MalformedXmlTest, IsAClearError) {
  const Malformed& c = GetParam();
  auto m = ParseOsmXml(c.xml, std::string(c.name) + ".osm");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(m.status().message().find(std::string(c.name) + ".osm"), std::string::npos)
      << m.status().message();
  EXPECT_NE(m.status().message().find(c.expect), std::string::npos) << m.status().message();
}

INSTANTIATE_TEST_SUITE_P(
    Cases, MalformedXmlTest,
    ::testing::Values(
        Malformed{"truncated", "<osm version='0.6'><node id='1' lat='47' lon='8'>",
                  "malformed XML"},
        Malformed{"mismatched", "<osm version='0.6'><node id='1' lat='47' lon='8'></way></osm>",
                  ":1:"},
        Malformed{"empty", "", "malformed XML"},
        Malformed{"garbage", "\x01\x02 not xml at all", "malformed XML"},
        Malformed{"html", "<html><body>404</body></html>", "root element is <html>"},
        Malformed{"change", "<osmChange version='0.6'><delete/></osmChange>", "osmChange"},
        Malformed{"bad_id", "<osm version='0.6'><node id='x1' lat='47' lon='8'/></osm>", "bad_id"},
        Malformed{"unquoted", "<osm version='0.6'><node id=1 lat='47' lon='8'/></osm>",
                  "malformed XML"}),
    [](const ::testing::TestParamInfo<Malformed>& p) { return std::string(p.param.name); });

// Every truncation and a run of byte flips of a real file: an error or a map, never a crash.
TEST(OsmMapTest, DamagedCopiesOfTheCampusNeverCrash) {
  const std::string xml = ReadText(testing::CampusMap());
  ASSERT_GT(xml.size(), 1000u);
  const std::size_t end = xml.rfind("</osm>");
  ASSERT_NE(end, std::string::npos);
  int cuts = 0;
  for (std::size_t cut = 0; cut < end; cut += end / 97, ++cuts) {
    auto m = ParseOsmXml(std::string_view(xml).substr(0, cut), "cut.osm");
    EXPECT_FALSE(m.ok()) << "cut at " << cut;  // before the closing </osm>: malformed
  }
  EXPECT_GE(cuts, 97);
  std::mt19937 rng(5);
  std::uniform_int_distribution<std::size_t> pos(0, xml.size() - 1);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int i = 0; i < 200; ++i) {
    std::string damaged = xml;
    for (int k = 0; k < 3; ++k) damaged[pos(rng)] = static_cast<char>(byte(rng));
    auto m = ParseOsmXml(damaged, "flipped.osm");
    if (m.ok()) {
      EXPECT_LE(m->nodes.size(), 156u);
    } else {
      EXPECT_FALSE(m.status().message().empty());
    }
  }
}

TEST(OsmMapTest, MissingFileIsNotFound) {
  auto m = LoadOsmFile("/nonexistent/dir/map.osm");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), core::StatusCode::kNotFound);
}

TEST(OsmMapTest, TruncatedPbfIsAClearError) {
  const auto path = std::filesystem::temp_directory_path() / "route_test_truncated.osm.pbf";
  {
    std::ofstream out(path, std::ios::binary);
    out << "\x00\x00\x00\x0e garbage that is not a PBF blob";
  }
  auto m = LoadOsmFile(path.string());
  std::filesystem::remove(path);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), core::StatusCode::kInvalidArgument);
}

// The campus map written to PBF with libosmium's own writer reads back the same.
TEST(OsmMapTest, PbfReadsLikeXml) {
  auto xml = LoadOsmFile(testing::CampusMap());
  ASSERT_TRUE(xml.ok()) << xml.status().ToString();
  const auto pbf = std::filesystem::temp_directory_path() / "route_test_campus.osm.pbf";
  std::filesystem::remove(pbf);
  {
    osmium::io::Reader reader(osmium::io::File(testing::CampusMap()));
    osmium::io::Writer writer(osmium::io::File(pbf.string()));
    while (osmium::memory::Buffer buffer = reader.read()) writer(std::move(buffer));
    writer.close();
    reader.close();
  }
  auto back = LoadOsmFile(pbf.string());
  std::filesystem::remove(pbf);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->nodes.size(), xml->nodes.size());
  ASSERT_EQ(back->ways.size(), xml->ways.size());
  for (std::size_t i = 0; i < xml->nodes.size(); ++i) {
    EXPECT_EQ(back->nodes[i].id, xml->nodes[i].id);
    EXPECT_NEAR(back->nodes[i].lat_deg, xml->nodes[i].lat_deg, 1e-7);
    EXPECT_EQ(back->nodes[i].tags, xml->nodes[i].tags);
  }
  for (std::size_t i = 0; i < xml->ways.size(); ++i) {
    EXPECT_EQ(back->ways[i].node_ids, xml->ways[i].node_ids);
    EXPECT_EQ(back->ways[i].tags, xml->ways[i].tags);
  }
}

}  // namespace
}  // namespace autopilot::mapping
