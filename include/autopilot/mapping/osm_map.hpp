#pragma once
// An OSM file (XML or PBF) read into plain values: the nodes, ways and relations that exist in
// the saved state of the file, with their tags. The router's graph and the place index are built
// from it.
//
// Files as users have them: exports from openstreetmap.org, Overpass and osmium (XML, PBF, and
// .gz/.bz2 compressed XML), and files saved by editors such as JOSM: negative ids (new objects),
// `action='modify'` (kept), `action='delete'` (dropped: libosmium ignores the attribute, so an
// expat pass over the XML collects those ids), either quote style, `visible='false'` (dropped).
//
// Units: WGS84 degrees. Thread safety: the loaders are free functions with no shared state;
// an OsmMap is a plain value.
//
// Edges: a missing or unreadable file is NotFound; malformed XML, a truncated PBF, an osmChange
// file or a file with no OSM root element is InvalidArgument naming the file, line and column
// where the parser knows them. A node with an invalid location is dropped and counted; a way
// keeps the ids of nodes the file lacks (counted in missing_node_refs), and users of the map skip
// them. Never throws.

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::mapping {

using OsmTags = std::vector<std::pair<std::string, std::string>>;

// The value of `key`, nullptr when the tag is absent.
const std::string* FindTag(const OsmTags& tags, std::string_view key);

enum class OsmType { kNode, kWay, kRelation };
const char* OsmTypeName(OsmType type);  // "node", "way", "relation"

struct OsmNode {
  std::int64_t id = 0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  OsmTags tags;
};

struct OsmWay {
  std::int64_t id = 0;
  std::vector<std::int64_t> node_ids;
  OsmTags tags;
};

struct OsmMember {
  OsmType type = OsmType::kNode;
  std::int64_t ref = 0;
  std::string role;
};

struct OsmRelation {
  std::int64_t id = 0;
  std::vector<OsmMember> members;
  OsmTags tags;
};

struct OsmLoadStats {
  int deleted_objects = 0;    // JOSM action='delete' or visible='false', dropped
  int modified_objects = 0;   // JOSM action='modify', kept
  int invalid_locations = 0;  // nodes without a valid lat/lon, dropped
  int missing_node_refs = 0;  // way node ids that no node of the file has
};

struct OsmMap {
  std::string source;  // file name, or the name given to ParseOsmXml
  std::vector<OsmNode> nodes;
  std::vector<OsmWay> ways;
  std::vector<OsmRelation> relations;
  // Bounding box of the nodes (not the file's <bounds>, which editors do not keep current).
  double min_lat_deg = 0.0;
  double max_lat_deg = 0.0;
  double min_lon_deg = 0.0;
  double max_lon_deg = 0.0;
  OsmLoadStats stats;

  // Index of the node with this id in `nodes`, -1 when absent.
  std::int64_t NodeIndex(std::int64_t id) const;
  const OsmNode* FindNode(std::int64_t id) const;

  std::unordered_map<std::int64_t, std::int64_t> node_index;  // id -> index in nodes
};

// Reads a file; the format comes from the suffix (.osm, .osm.gz, .osm.bz2, .osm.pbf, .pbf),
// else from the first byte ('<' is XML, anything else PBF).
core::StatusOr<OsmMap> LoadOsmFile(const std::string& path);

// Parses OSM XML held in memory; `source_name` names it in messages.
core::StatusOr<OsmMap> ParseOsmXml(std::string_view xml, const std::string& source_name);

}  // namespace autopilot::mapping
