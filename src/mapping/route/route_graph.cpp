// Builds the routable graph: profile rules per way, barriers per node, geodesic edge lengths,
// CSR adjacency of the allowed directions, union-find components.

#include "autopilot/mapping/route_graph.hpp"

#include <GeographicLib/Geodesic.hpp>
#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

namespace autopilot::mapping {
namespace {

bool Contains(const std::vector<std::string>& list, const std::string& v) {
  return std::find(list.begin(), list.end(), v) != list.end();
}

enum class Access { kUnspecified, kAllowed, kDenied };

Access EvaluateAccess(const OsmTags& tags, const RouteProfile& p) {
  for (const std::string& key : p.access_keys) {
    const std::string* v = FindTag(tags, key);
    if (v == nullptr) continue;
    if (*v == "private") return p.allow_private ? Access::kAllowed : Access::kDenied;
    return Contains(p.allowed_access, *v) ? Access::kAllowed : Access::kDenied;
  }
  return Access::kUnspecified;
}

// +1 along the way, -1 against it, 0 both ways.
int OnewayOf(const std::string* v) {
  if (v == nullptr) return 0;
  if (*v == "yes" || *v == "true" || *v == "1") return 1;
  if (*v == "-1" || *v == "reverse") return -1;
  return 0;  // no, false, 0, and the time-dependent alternating/reversible
}

int Direction(const OsmTags& tags, const HighwayRule& rule) {
  if (const std::string* foot = FindTag(tags, "oneway:foot");
      foot != nullptr && !rule.respect_oneway) {
    return OnewayOf(foot);
  }
  if (!rule.respect_oneway) return 0;
  const std::string* oneway = FindTag(tags, "oneway");
  if (oneway != nullptr) return OnewayOf(oneway);
  const std::string* junction = FindTag(tags, "junction");
  if (junction != nullptr && (*junction == "roundabout" || *junction == "circular")) return 1;
  return 0;
}

int Find(std::vector<std::int32_t>& parent, std::int32_t i) {
  while (parent[static_cast<std::size_t>(i)] != i) {
    auto& p = parent[static_cast<std::size_t>(i)];
    p = parent[static_cast<std::size_t>(p)];
    i = p;
  }
  return i;
}

}  // namespace

GeoOrigin CentreOf(const OsmMap& map) {
  return {0.5 * (map.min_lat_deg + map.max_lat_deg), 0.5 * (map.min_lon_deg + map.max_lon_deg),
          0.0};
}

core::Status RouteProfile::Validate() const {
  if (highways.empty()) return core::InvalidArgumentError("route profile: no highway types");
  for (std::size_t i = 0; i < highways.size(); ++i) {
    const HighwayRule& r = highways[i];
    const std::string where = "route profile: highway '" + r.highway + "': ";
    if (r.highway.empty()) return core::InvalidArgumentError("route profile: empty highway type");
    if (!(r.speed_mps > 0.0 && r.speed_mps <= 20.0)) {
      return core::InvalidArgumentError(where + "speed_mps must be in (0, 20]");
    }
    if (!(r.cost_factor >= 1.0 && r.cost_factor <= 1000.0)) {
      return core::InvalidArgumentError(where + "cost_factor must be in [1, 1000]");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (highways[j].highway == r.highway) return core::InvalidArgumentError(where + "twice");
    }
  }
  if (access_keys.empty()) return core::InvalidArgumentError("route profile: no access keys");
  for (const auto& [surface, factor] : surface_cost_factor) {
    if (!(factor >= 1.0 && factor <= 1000.0)) {
      return core::InvalidArgumentError("route profile: surface '" + surface +
                                        "': cost factor must be in [1, 1000]");
    }
  }
  return core::Status::Ok();
}

std::span<const GraphArc> RouteGraph::OutArcs(std::int32_t node) const {
  const auto n = static_cast<std::size_t>(node);
  const auto b = static_cast<std::size_t>(arc_begin_[n]);
  const auto e = static_cast<std::size_t>(arc_begin_[n + 1]);
  return std::span<const GraphArc>(arcs_).subspan(b, e - b);
}

std::int32_t RouteGraph::NodeOfOsmId(std::int64_t osm_id) const {
  const auto it = std::lower_bound(osm_to_node_.begin(), osm_to_node_.end(),
                                   std::pair<std::int64_t, std::int32_t>{osm_id, -1});
  return it != osm_to_node_.end() && it->first == osm_id ? it->second : -1;
}

std::int32_t RouteGraph::EdgeBetween(std::int64_t osm_a, std::int64_t osm_b) const {
  const std::int32_t a = NodeOfOsmId(osm_a);
  const std::int32_t b = NodeOfOsmId(osm_b);
  if (a < 0 || b < 0) return -1;
  std::int32_t best = -1;
  for (const std::int32_t n : {a, b}) {
    for (const GraphArc& arc : OutArcs(n)) {
      if (arc.to != (n == a ? b : a)) continue;
      if (best < 0 || edges_[static_cast<std::size_t>(arc.edge)].cost <
                          edges_[static_cast<std::size_t>(best)].cost) {
        best = arc.edge;
      }
    }
  }
  return best;
}

core::StatusOr<RouteGraph> RouteGraph::Build(const OsmMap& map, const RouteProfile& profile,
                                             const GeoOrigin& origin) {
  AUTOPILOT_RETURN_IF_ERROR(profile.Validate());
  if (!(std::abs(origin.lat_deg) <= 90.0 && std::abs(origin.lon_deg) <= 180.0)) {
    return core::InvalidArgumentError("route graph: origin out of range");
  }
  RouteGraph g;
  g.profile_ = profile;
  g.origin_ = origin;
  GraphStats& st = g.stats_;

  // Nodes the robot cannot pass.
  std::vector<bool> impassable(map.nodes.size(), false);
  for (std::size_t i = 0; i < map.nodes.size(); ++i) {
    const OsmTags& tags = map.nodes[i].tags;
    if (tags.empty()) continue;
    const std::string* barrier = FindTag(tags, "barrier");
    if ((barrier != nullptr && Contains(profile.impassable_barriers, *barrier)) ||
        EvaluateAccess(tags, profile) == Access::kDenied) {
      impassable[i] = true;
      ++st.impassable_nodes;
    }
  }

  const GeographicLib::LocalCartesian frame(origin.lat_deg, origin.lon_deg, origin.alt_m);
  const GeographicLib::Geodesic& geod = GeographicLib::Geodesic::WGS84();
  std::unordered_map<std::int64_t, std::int32_t> node_of;  // map node index -> graph node
  auto graph_node = [&](std::int64_t map_index) {
    auto [it, inserted] =
        node_of.try_emplace(map_index, static_cast<std::int32_t>(g.nodes_.size()));
    if (inserted) {
      const OsmNode& n = map.nodes[static_cast<std::size_t>(map_index)];
      GraphNode out;
      out.osm_id = n.id;
      out.lat_deg = n.lat_deg;
      out.lon_deg = n.lon_deg;
      double z = 0.0;
      frame.Forward(n.lat_deg, n.lon_deg, origin.alt_m, out.x_m, out.y_m, z);
      g.nodes_.push_back(out);
    }
    return it->second;
  };

  for (const OsmWay& way : map.ways) {
    const std::string* highway = FindTag(way.tags, "highway");
    if (highway == nullptr) continue;
    ++st.highway_ways;
    const auto rule_it = std::find_if(profile.highways.begin(), profile.highways.end(),
                                      [&](const HighwayRule& r) { return r.highway == *highway; });
    if (rule_it == profile.highways.end()) {
      ++st.excluded_type_ways;
      continue;
    }
    if (EvaluateAccess(way.tags, profile) == Access::kDenied) {
      ++st.excluded_access_ways;
      continue;
    }
    const HighwayRule& rule = *rule_it;
    double factor = rule.cost_factor;
    if (const std::string* surface = FindTag(way.tags, "surface"); surface != nullptr) {
      for (const auto& [s, f] : profile.surface_cost_factor) {
        if (s == *surface) factor *= f;
      }
    }
    const int dir = Direction(way.tags, rule);
    bool used = false;
    std::int64_t prev = -1;  // map index of the previous usable node, -1 after a cut
    for (const std::int64_t id : way.node_ids) {
      const std::int64_t cur = map.NodeIndex(id);
      if (cur < 0) {
        if (prev >= 0) ++st.skipped_missing_refs;
        prev = -1;
        continue;
      }
      if (impassable[static_cast<std::size_t>(cur)]) {
        prev = -1;
        continue;
      }
      if (prev >= 0 && prev != cur) {
        const OsmNode& a = map.nodes[static_cast<std::size_t>(prev)];
        const OsmNode& b = map.nodes[static_cast<std::size_t>(cur)];
        double length_m = 0.0;
        geod.Inverse(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg, length_m);
        if (length_m > 0.0) {
          GraphEdge e;
          e.from = graph_node(prev);
          e.to = graph_node(cur);
          e.way_id = way.id;
          e.rule = static_cast<std::int32_t>(rule_it - profile.highways.begin());
          e.length_m = length_m;
          e.cost = length_m * factor;
          e.speed_mps = rule.speed_mps;
          e.forward = dir >= 0;
          e.backward = dir <= 0;
          if (dir != 0) ++st.oneway_edges;
          g.edges_.push_back(e);
          used = true;
        }
      }
      prev = cur;
    }
    if (used) ++st.routable_ways;
  }
  if (g.edges_.empty()) {
    return core::InvalidArgumentError(
        map.source + ": no routable ways for the profile (" + std::to_string(st.highway_ways) +
        " highway ways: " + std::to_string(st.excluded_type_ways) + " of excluded types, " +
        std::to_string(st.excluded_access_ways) + " denied by access tags)");
  }

  // CSR adjacency of the allowed directions.
  const std::size_t n = g.nodes_.size();
  g.arc_begin_.assign(n + 1, 0);
  for (const GraphEdge& e : g.edges_) {
    if (e.forward) ++g.arc_begin_[static_cast<std::size_t>(e.from) + 1];
    if (e.backward) ++g.arc_begin_[static_cast<std::size_t>(e.to) + 1];
  }
  std::partial_sum(g.arc_begin_.begin(), g.arc_begin_.end(), g.arc_begin_.begin());
  g.arcs_.resize(static_cast<std::size_t>(g.arc_begin_[n]));
  std::vector<std::int32_t> fill(g.arc_begin_.begin(), g.arc_begin_.end() - 1);
  for (std::size_t i = 0; i < g.edges_.size(); ++i) {
    const GraphEdge& e = g.edges_[i];
    const auto edge = static_cast<std::int32_t>(i);
    if (e.forward)
      g.arcs_[static_cast<std::size_t>(fill[static_cast<std::size_t>(e.from)]++)] = {e.to, edge};
    if (e.backward)
      g.arcs_[static_cast<std::size_t>(fill[static_cast<std::size_t>(e.to)]++)] = {e.from, edge};
  }

  // Components of the undirected graph, numbered by size, largest first.
  std::vector<std::int32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  for (const GraphEdge& e : g.edges_) {
    const int ra = Find(parent, e.from);
    const int rb = Find(parent, e.to);
    if (ra != rb) parent[static_cast<std::size_t>(ra)] = rb;
  }
  std::vector<std::int32_t> size_of_root(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    ++size_of_root[static_cast<std::size_t>(Find(parent, static_cast<std::int32_t>(i)))];
  std::vector<std::int32_t> roots;
  for (std::size_t i = 0; i < n; ++i) {
    if (size_of_root[i] > 0) roots.push_back(static_cast<std::int32_t>(i));
  }
  std::stable_sort(roots.begin(), roots.end(), [&](std::int32_t a, std::int32_t b) {
    return size_of_root[static_cast<std::size_t>(a)] > size_of_root[static_cast<std::size_t>(b)];
  });
  std::vector<std::int32_t> label_of_root(n, -1);
  for (std::size_t c = 0; c < roots.size(); ++c) {
    label_of_root[static_cast<std::size_t>(roots[c])] = static_cast<std::int32_t>(c);
    g.component_sizes_.push_back(size_of_root[static_cast<std::size_t>(roots[c])]);
  }
  for (std::size_t i = 0; i < n; ++i) {
    g.nodes_[i].component =
        label_of_root[static_cast<std::size_t>(Find(parent, static_cast<std::int32_t>(i)))];
  }

  g.osm_to_node_.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    g.osm_to_node_.emplace_back(g.nodes_[i].osm_id, static_cast<std::int32_t>(i));
  }
  std::sort(g.osm_to_node_.begin(), g.osm_to_node_.end());
  return g;
}

}  // namespace autopilot::mapping
