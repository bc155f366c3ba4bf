#include "autopilot/mapping/building_outlines.hpp"

#include <GeographicLib/LocalCartesian.hpp>

namespace autopilot::mapping {
namespace {

bool IsBuilding(const OsmTags& tags) {
  const std::string* b = FindTag(tags, "building");
  return b != nullptr && *b != "no";
}

}  // namespace

BuildingOutlines ExtractBuildingOutlines(const OsmMap& map, const GeoOrigin& origin) {
  BuildingOutlines out;
  const GeographicLib::LocalCartesian frame(origin.lat_deg, origin.lon_deg, origin.alt_m);
  for (const OsmWay& way : map.ways) {
    if (!IsBuilding(way.tags)) continue;
    std::vector<Eigen::Vector2d> ring;
    for (const std::int64_t id : way.node_ids) {
      const OsmNode* n = map.FindNode(id);
      if (n == nullptr) continue;
      double x = 0.0, y = 0.0, z = 0.0;
      frame.Forward(n->lat_deg, n->lon_deg, origin.alt_m, x, y, z);
      ring.emplace_back(x, y);
    }
    if (ring.size() >= 2 && (ring.front() - ring.back()).norm() < 1e-6) ring.pop_back();
    if (ring.size() < 3) {
      ++out.skipped_ways;
      continue;
    }
    out.rings.push_back(std::move(ring));
  }
  for (const OsmRelation& r : map.relations) {
    if (IsBuilding(r.tags)) ++out.skipped_relations;
  }
  return out;
}

}  // namespace autopilot::mapping
