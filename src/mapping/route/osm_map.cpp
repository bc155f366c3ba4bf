// OSM files through libosmium; an expat pass over XML first validates it and collects the
// editor's `action` attributes that libosmium does not report.

#include "autopilot/mapping/osm_map.hpp"

#include <expat.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <osmium/handler.hpp>
#include <osmium/io/any_compression.hpp>
#include <osmium/io/any_input.hpp>
#include <osmium/visitor.hpp>
#include <unordered_set>

namespace autopilot::mapping {
namespace {

// Ids JOSM marks action='delete', per type, and the count of action='modify'.
struct EditorActions {
  std::unordered_set<std::int64_t> deleted[3];
  int modified = 0;
};

struct ExpatState {
  XML_Parser parser = nullptr;
  EditorActions* actions = nullptr;
  int depth = 0;
  std::string root_error;
};

int TypeIndex(std::string_view element) {
  if (element == "node") return 0;
  if (element == "way") return 1;
  if (element == "relation") return 2;
  return -1;
}

void XMLCALL OnStart(void* data, const XML_Char* name, const XML_Char** attrs) {
  auto* st = static_cast<ExpatState*>(data);
  const std::string_view element(name);
  ++st->depth;
  if (st->depth == 1) {
    if (element == "osmChange") {
      st->root_error = "is an osmChange file (a diff), not a map";
    } else if (element != "osm") {
      st->root_error = "root element is <" + std::string(element) + ">, not <osm>";
    }
    if (!st->root_error.empty()) XML_StopParser(st->parser, XML_FALSE);
    return;
  }
  const int type = TypeIndex(element);
  if (st->depth != 2 || type < 0) return;
  std::string_view id;
  std::string_view action;
  for (int i = 0; attrs[i] != nullptr && attrs[i + 1] != nullptr; i += 2) {
    const std::string_view key(attrs[i]);
    if (key == "id") id = attrs[i + 1];
    if (key == "action") action = attrs[i + 1];
  }
  if (action == "modify") ++st->actions->modified;
  if (action != "delete") return;
  std::int64_t value = 0;
  try {
    std::size_t used = 0;
    value = std::stoll(std::string(id), &used);
    if (used != id.size()) return;  // osmium reports the bad id itself
  } catch (const std::exception&) {
    return;
  }
  st->actions->deleted[type].insert(value);
}

void XMLCALL OnEnd(void* data, const XML_Char* /*name*/) {
  --static_cast<ExpatState*>(data)->depth;
}

core::Status ScanXml(std::string_view xml, const std::string& source, EditorActions* actions) {
  if (xml.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    return core::InvalidArgumentError(source + ": XML larger than 2 GiB; convert it to PBF");
  }
  ExpatState st;
  st.actions = actions;
  st.parser = XML_ParserCreate(nullptr);
  if (st.parser == nullptr) return core::InternalError("expat: cannot create a parser");
  XML_SetUserData(st.parser, &st);
  XML_SetElementHandler(st.parser, OnStart, OnEnd);
  const XML_Status rc = XML_Parse(st.parser, xml.data(), static_cast<int>(xml.size()), XML_TRUE);
  core::Status status;
  if (!st.root_error.empty()) {
    status = core::InvalidArgumentError(source + ": " + st.root_error);
  } else if (rc != XML_STATUS_OK) {
    status = core::InvalidArgumentError(
        source + ":" + std::to_string(XML_GetCurrentLineNumber(st.parser)) + ":" +
        std::to_string(XML_GetCurrentColumnNumber(st.parser) + 1) +
        ": malformed XML: " + XML_ErrorString(XML_GetErrorCode(st.parser)));
  }
  XML_ParserFree(st.parser);
  return status;
}

OsmTags CopyTags(const osmium::TagList& list) {
  OsmTags tags;
  tags.reserve(list.size());
  for (const osmium::Tag& t : list) tags.emplace_back(t.key(), t.value());
  return tags;
}

class Collector : public osmium::handler::Handler {
 public:
  Collector(const EditorActions& actions, OsmMap* map) : actions_(actions), map_(map) {}

  void node(const osmium::Node& n) {
    if (Dropped(n, 0)) return;
    if (!n.location().valid()) {
      ++map_->stats.invalid_locations;
      return;
    }
    OsmNode out;
    out.id = n.id();
    out.lat_deg = n.location().lat();
    out.lon_deg = n.location().lon();
    out.tags = CopyTags(n.tags());
    map_->nodes.push_back(std::move(out));
  }

  void way(const osmium::Way& w) {
    if (Dropped(w, 1)) return;
    OsmWay out;
    out.id = w.id();
    out.node_ids.reserve(w.nodes().size());
    for (const osmium::NodeRef& r : w.nodes()) out.node_ids.push_back(r.ref());
    out.tags = CopyTags(w.tags());
    map_->ways.push_back(std::move(out));
  }

  void relation(const osmium::Relation& r) {
    if (Dropped(r, 2)) return;
    OsmRelation out;
    out.id = r.id();
    for (const osmium::RelationMember& m : r.members()) {
      OsmMember member;
      switch (m.type()) {
        case osmium::item_type::node:
          member.type = OsmType::kNode;
          break;
        case osmium::item_type::way:
          member.type = OsmType::kWay;
          break;
        case osmium::item_type::relation:
          member.type = OsmType::kRelation;
          break;
        default:
          continue;
      }
      member.ref = m.ref();
      member.role = m.role();
      out.members.push_back(std::move(member));
    }
    out.tags = CopyTags(r.tags());
    map_->relations.push_back(std::move(out));
  }

 private:
  bool Dropped(const osmium::OSMObject& o, int type) {
    if (o.visible() && actions_.deleted[type].count(o.id()) == 0) return false;
    ++map_->stats.deleted_objects;
    return true;
  }

  const EditorActions& actions_;
  OsmMap* map_;
};

void Finish(OsmMap* map) {
  map->node_index.reserve(map->nodes.size());
  map->min_lat_deg = map->min_lon_deg = std::numeric_limits<double>::infinity();
  map->max_lat_deg = map->max_lon_deg = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < map->nodes.size(); ++i) {
    const OsmNode& n = map->nodes[i];
    map->node_index[n.id] = static_cast<std::int64_t>(i);
    map->min_lat_deg = std::min(map->min_lat_deg, n.lat_deg);
    map->max_lat_deg = std::max(map->max_lat_deg, n.lat_deg);
    map->min_lon_deg = std::min(map->min_lon_deg, n.lon_deg);
    map->max_lon_deg = std::max(map->max_lon_deg, n.lon_deg);
  }
  if (map->nodes.empty()) {
    map->min_lat_deg = map->max_lat_deg = 0.0;
    map->min_lon_deg = map->max_lon_deg = 0.0;
  }
  for (const OsmWay& w : map->ways) {
    for (std::int64_t id : w.node_ids) {
      if (map->node_index.count(id) == 0) ++map->stats.missing_node_refs;
    }
  }
}

// Runs libosmium over `file`; exceptions become a Status naming `source`.
core::StatusOr<OsmMap> Read(const osmium::io::File& file, const EditorActions& actions,
                            const std::string& source) {
  OsmMap map;
  map.source = source;
  map.stats.deleted_objects = 0;
  map.stats.modified_objects = actions.modified;
  try {
    Collector collector(actions, &map);
    osmium::io::Reader reader(file);
    osmium::apply(reader, collector);
    reader.close();
  } catch (const osmium::xml_error& e) {
    return core::InvalidArgumentError(source + ":" + std::to_string(e.line) + ":" +
                                      std::to_string(e.column) + ": " + e.error_string);
  } catch (const std::exception& e) {
    return core::InvalidArgumentError(source + ": not a readable OSM file: " + e.what());
  }
  Finish(&map);
  return map;
}

}  // namespace

const std::string* FindTag(const OsmTags& tags, std::string_view key) {
  for (const auto& [k, v] : tags) {
    if (k == key) return &v;
  }
  return nullptr;
}

const char* OsmTypeName(OsmType type) {
  switch (type) {
    case OsmType::kNode:
      return "node";
    case OsmType::kWay:
      return "way";
    case OsmType::kRelation:
      return "relation";
  }
  return "?";
}

std::int64_t OsmMap::NodeIndex(std::int64_t id) const {
  const auto it = node_index.find(id);
  return it == node_index.end() ? -1 : it->second;
}

const OsmNode* OsmMap::FindNode(std::int64_t id) const {
  const std::int64_t i = NodeIndex(id);
  return i < 0 ? nullptr : &nodes[static_cast<std::size_t>(i)];
}

core::StatusOr<OsmMap> ParseOsmXml(std::string_view xml, const std::string& source_name) {
  EditorActions actions;
  AUTOPILOT_RETURN_IF_ERROR(ScanXml(xml, source_name, &actions));
  const osmium::io::File file(xml.data(), xml.size(), "osm");
  return Read(file, actions, source_name);
}

core::StatusOr<OsmMap> LoadOsmFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return core::NotFoundError(path + ": no such OSM file");
  }
  osmium::io::File file(path);
  if (file.format() == osmium::io::file_format::unknown) {
    std::ifstream in(path, std::ios::binary);
    char first = '\0';
    while (in.get(first) && (first == ' ' || first == '\n' || first == '\r' || first == '\t')) {
    }
    file = osmium::io::File(path, first == '<' ? "osm" : "pbf");
  }
  if (file.format() != osmium::io::file_format::xml) return Read(file, EditorActions{}, path);

  // XML: decompress once, validate and collect editor actions with expat, parse the same text.
  std::string xml;
  try {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return core::NotFoundError(path + ": cannot open");
    auto decompressor =
        osmium::io::CompressionFactory::instance().create_decompressor(file.compression(), fd);
    for (std::string chunk = decompressor->read(); !chunk.empty(); chunk = decompressor->read()) {
      xml += chunk;
    }
    decompressor->close();
  } catch (const std::exception& e) {
    return core::InvalidArgumentError(path + ": cannot decompress: " + e.what());
  }
  return ParseOsmXml(xml, path);
}

}  // namespace autopilot::mapping
