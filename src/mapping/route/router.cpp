// Snapping (boost::geometry R-tree of edge segments in ENU), A*/Dijkstra with virtual end nodes
// on the split end edges, route densification.

#include "autopilot/mapping/router.hpp"

#include <GeographicLib/Constants.hpp>
#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <boost/geometry.hpp>
#include <boost/geometry/index/rtree.hpp>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>
#include <queue>
#include <utility>

namespace autopilot::mapping {
namespace {

namespace bg = boost::geometry;
namespace bgi = boost::geometry::index;
using Pt = bg::model::point<double, 2, bg::cs::cartesian>;
using Seg = bg::model::segment<Pt>;
using SegValue = std::pair<Seg, std::int32_t>;
using SegTree = bgi::rtree<SegValue, bgi::rstar<16>>;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

double LowerBoundRadiusM() {
  const double a = GeographicLib::Constants::WGS84_a();
  const double f = GeographicLib::Constants::WGS84_f();
  return a * (1.0 - f * (2.0 - f));
}

struct Unit3 {
  double x = 0.0, y = 0.0, z = 0.0;
};

Unit3 UnitVector(double lat_deg, double lon_deg) {
  const double lat = lat_deg * kDegToRad;
  const double lon = lon_deg * kDegToRad;
  return {std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat)};
}

// Great-circle distance from the chord between unit vectors: 2 R asin(|u - v| / 2).
double ChordDistance(const Unit3& u, const Unit3& v, double radius_m) {
  const double dx = u.x - v.x, dy = u.y - v.y, dz = u.z - v.z;
  const double half_chord = 0.5 * std::sqrt(dx * dx + dy * dy + dz * dz);
  return 2.0 * radius_m * std::asin(std::min(1.0, half_chord));
}

std::string OneDecimal(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.1f", v);
  return buf;
}

// One way into the search from the start point, or out of it to the goal point.
struct EndArc {
  std::int32_t node = -1;
  double cost = 0.0;
  double length_m = 0.0;
};

}  // namespace

struct Router::Impl {
  const RouteGraph* graph = nullptr;
  Options options;
  GeographicLib::LocalCartesian frame;
  SegTree tree;
  std::vector<Unit3> unit;
  std::vector<std::uint8_t> blocked;
  int blocked_count = 0;
  double radius_m = LowerBoundRadiusM();

  const GraphEdge& Edge(std::int32_t e) const {
    return graph->edges()[static_cast<std::size_t>(e)];
  }
  const GraphNode& Node(std::int32_t n) const {
    return graph->nodes()[static_cast<std::size_t>(n)];
  }
  bool Blocked(std::int32_t e) const { return blocked[static_cast<std::size_t>(e)] != 0; }

  EdgePoint PointOn(std::int32_t e, double t) const {
    const GraphEdge& edge = Edge(e);
    const GraphNode& a = Node(edge.from);
    const GraphNode& b = Node(edge.to);
    EdgePoint p;
    p.edge = e;
    p.fraction = t;
    if (t <= 0.0 || t >= 1.0) {
      const GraphNode& n = t <= 0.0 ? a : b;
      p.fraction = t <= 0.0 ? 0.0 : 1.0;
      p.x_m = n.x_m;
      p.y_m = n.y_m;
      p.lat_deg = n.lat_deg;
      p.lon_deg = n.lon_deg;
      return p;
    }
    p.x_m = a.x_m + t * (b.x_m - a.x_m);
    p.y_m = a.y_m + t * (b.y_m - a.y_m);
    double h = 0.0;
    frame.Reverse(p.x_m, p.y_m, 0.0, p.lat_deg, p.lon_deg, h);
    return p;
  }

  // Start seeds from an edge point: to either end where the direction is allowed.
  std::vector<EndArc> Seeds(const EdgePoint& p, bool honour_blocked) const {
    const GraphEdge& e = Edge(p.edge);
    std::vector<EndArc> out;
    if (p.fraction <= 0.0) return {{e.from, 0.0, 0.0}};
    if (p.fraction >= 1.0) return {{e.to, 0.0, 0.0}};
    if (honour_blocked && Blocked(p.edge)) return out;
    if (e.backward) out.push_back({e.from, p.fraction * e.cost, p.fraction * e.length_m});
    if (e.forward) {
      out.push_back({e.to, (1.0 - p.fraction) * e.cost, (1.0 - p.fraction) * e.length_m});
    }
    return out;
  }

  // Ways into the goal point from the ends of its edge.
  std::vector<EndArc> GoalArcs(const EdgePoint& p, bool honour_blocked) const {
    const GraphEdge& e = Edge(p.edge);
    std::vector<EndArc> out;
    if (p.fraction <= 0.0) return {{e.from, 0.0, 0.0}};
    if (p.fraction >= 1.0) return {{e.to, 0.0, 0.0}};
    if (honour_blocked && Blocked(p.edge)) return out;
    if (e.forward) out.push_back({e.from, p.fraction * e.cost, p.fraction * e.length_m});
    if (e.backward) {
      out.push_back({e.to, (1.0 - p.fraction) * e.cost, (1.0 - p.fraction) * e.length_m});
    }
    return out;
  }

  struct Result {
    bool found = false;
    std::vector<std::int32_t> nodes;  // start side first
    bool direct = false;              // from and to on one edge, no node passed
    std::int32_t settled = 0;
    double cost = 0.0;
  };

  Result Search(const EdgePoint& from, const EdgePoint& to, bool use_heuristic,
                bool honour_blocked) const {
    const auto n = static_cast<std::int32_t>(graph->nodes().size());
    const std::int32_t goal = n;
    constexpr std::int32_t kSeed = -1;
    constexpr std::int32_t kDirect = -2;
    std::vector<double> g(static_cast<std::size_t>(n) + 1, kInf);
    std::vector<std::int32_t> parent(static_cast<std::size_t>(n) + 1, kSeed);
    std::vector<std::uint8_t> closed(static_cast<std::size_t>(n) + 1, 0);
    const Unit3 goal_unit = UnitVector(to.lat_deg, to.lon_deg);
    std::vector<double> h_cache(use_heuristic ? static_cast<std::size_t>(n) : 0, -1.0);
    auto h = [&](std::int32_t v) {
      if (!use_heuristic || v == goal) return 0.0;
      double& cached = h_cache[static_cast<std::size_t>(v)];
      if (cached < 0.0)
        cached = ChordDistance(unit[static_cast<std::size_t>(v)], goal_unit, radius_m);
      return cached;
    };
    using Entry = std::pair<double, std::int32_t>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
    auto push = [&](std::int32_t v, double cost, std::int32_t from_node) {
      if (cost >= g[static_cast<std::size_t>(v)]) return;
      g[static_cast<std::size_t>(v)] = cost;
      parent[static_cast<std::size_t>(v)] = from_node;
      open.emplace(cost + h(v), v);
    };
    const bool check_blocked = honour_blocked && blocked_count > 0;
    auto edge_open = [&](std::int32_t e) { return !check_blocked || !Blocked(e); };
    const std::vector<EndArc> seeds = Seeds(from, check_blocked);
    const std::vector<EndArc> into_goal = GoalArcs(to, check_blocked);
    for (const EndArc& s : seeds) push(s.node, s.cost, kSeed);
    if (from.edge == to.edge && edge_open(from.edge)) {
      const GraphEdge& e = Edge(from.edge);
      const double d = to.fraction - from.fraction;
      if (d == 0.0 || (d > 0.0 && e.forward) || (d < 0.0 && e.backward)) {
        push(goal, std::abs(d) * e.cost, kDirect);
      }
    }
    Result r;
    while (!open.empty()) {
      const std::int32_t v = open.top().second;
      open.pop();
      if (closed[static_cast<std::size_t>(v)] != 0) continue;
      closed[static_cast<std::size_t>(v)] = 1;
      ++r.settled;
      if (v == goal) break;
      const double gv = g[static_cast<std::size_t>(v)];
      for (const GraphArc& arc : graph->OutArcs(v)) {
        if (!edge_open(arc.edge) || closed[static_cast<std::size_t>(arc.to)] != 0) continue;
        push(arc.to, gv + Edge(arc.edge).cost, v);
      }
      for (const EndArc& a : into_goal) {
        if (a.node == v) push(goal, gv + a.cost, v);
      }
    }
    if (closed[static_cast<std::size_t>(goal)] == 0) return r;
    r.found = true;
    r.cost = g[static_cast<std::size_t>(goal)];
    if (parent[static_cast<std::size_t>(goal)] == kDirect) {
      r.direct = true;
      return r;
    }
    for (std::int32_t v = parent[static_cast<std::size_t>(goal)]; v != kSeed;
         v = parent[static_cast<std::size_t>(v)]) {
      r.nodes.push_back(v);
    }
    std::reverse(r.nodes.begin(), r.nodes.end());
    return r;
  }
};

core::Status Router::Options::Validate() const {
  if (!(max_snap_distance_m > 0.0 && max_snap_distance_m <= 1e6)) {
    return core::InvalidArgumentError("router: max_snap_distance_m must be in (0, 1e6]");
  }
  if (!(waypoint_spacing_m > 0.0 && waypoint_spacing_m <= 1000.0)) {
    return core::InvalidArgumentError("router: waypoint_spacing_m must be in (0, 1000]");
  }
  return core::Status::Ok();
}

double GeodesicLowerBoundM(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg) {
  return ChordDistance(UnitVector(lat1_deg, lon1_deg), UnitVector(lat2_deg, lon2_deg),
                       LowerBoundRadiusM());
}

Router::Router(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Router::Router(Router&&) noexcept = default;
Router& Router::operator=(Router&&) noexcept = default;
Router::~Router() = default;

core::StatusOr<Router> Router::Create(const RouteGraph& graph, const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>();
  impl->graph = &graph;
  impl->options = options;
  const GeoOrigin& o = graph.origin();
  impl->frame = GeographicLib::LocalCartesian(o.lat_deg, o.lon_deg, o.alt_m);
  std::vector<SegValue> segments;
  segments.reserve(graph.edges().size());
  for (std::size_t i = 0; i < graph.edges().size(); ++i) {
    const GraphEdge& e = graph.edges()[i];
    const GraphNode& a = graph.nodes()[static_cast<std::size_t>(e.from)];
    const GraphNode& b = graph.nodes()[static_cast<std::size_t>(e.to)];
    segments.emplace_back(Seg(Pt(a.x_m, a.y_m), Pt(b.x_m, b.y_m)), static_cast<std::int32_t>(i));
  }
  impl->tree = SegTree(segments.begin(), segments.end());  // packed bulk load
  impl->unit.reserve(graph.nodes().size());
  for (const GraphNode& n : graph.nodes()) impl->unit.push_back(UnitVector(n.lat_deg, n.lon_deg));
  impl->blocked.assign(graph.edges().size(), 0);
  return Router(std::move(impl));
}

const RouteGraph& Router::graph() const { return *impl_->graph; }

void Router::ToXy(double lat_deg, double lon_deg, double* x_m, double* y_m) const {
  double z = 0.0;
  impl_->frame.Forward(lat_deg, lon_deg, impl_->graph->origin().alt_m, *x_m, *y_m, z);
}

void Router::ToLatLon(double x_m, double y_m, double* lat_deg, double* lon_deg) const {
  double h = 0.0;
  impl_->frame.Reverse(x_m, y_m, 0.0, *lat_deg, *lon_deg, h);
}

core::StatusOr<EdgePoint> Router::Snap(double lat_deg, double lon_deg) const {
  if (!(std::abs(lat_deg) <= 90.0 && std::abs(lon_deg) <= 180.0)) {
    return core::InvalidArgumentError("snap: latitude/longitude out of range");
  }
  double x = 0.0;
  double y = 0.0;
  ToXy(lat_deg, lon_deg, &x, &y);
  return SnapXy(x, y);
}

core::StatusOr<EdgePoint> Router::SnapXy(double x_m, double y_m) const {
  if (!std::isfinite(x_m) || !std::isfinite(y_m)) {
    return core::InvalidArgumentError("snap: point is not finite");
  }
  const Impl& m = *impl_;
  const bool largest_only = m.options.snap_to_largest_component;
  std::vector<SegValue> near;
  m.tree.query(bgi::nearest(Pt(x_m, y_m), 4) && bgi::satisfies([&](const SegValue& v) {
                 if (m.Blocked(v.second)) return false;
                 return !largest_only || m.Node(m.Edge(v.second).from).component == 0;
               }),
               std::back_inserter(near));
  double best_d = kInf;
  std::int32_t best_e = -1;
  double best_t = 0.0;
  for (const SegValue& v : near) {
    const double ax = bg::get<0, 0>(v.first), ay = bg::get<0, 1>(v.first);
    const double bx = bg::get<1, 0>(v.first), by = bg::get<1, 1>(v.first);
    const double dx = bx - ax, dy = by - ay;
    const double len2 = dx * dx + dy * dy;
    double t = len2 > 0.0 ? ((x_m - ax) * dx + (y_m - ay) * dy) / len2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    const double d = std::hypot(ax + t * dx - x_m, ay + t * dy - y_m);
    if (d < best_d || (d == best_d && v.second < best_e)) {
      best_d = d;
      best_e = v.second;
      best_t = t;
    }
  }
  if (best_e < 0) return core::NotFoundError("no route: no usable edge to snap to");
  if (best_d > m.options.max_snap_distance_m) {
    return core::NotFoundError("no route: the point is " + OneDecimal(best_d) +
                               " m from the nearest routable way (max_snap_distance_m " +
                               OneDecimal(m.options.max_snap_distance_m) + ")");
  }
  EdgePoint p = m.PointOn(best_e, best_t);
  p.distance_m = best_d;
  return p;
}

core::StatusOr<EdgePoint> Router::AtNode(std::int32_t node) const {
  const RouteGraph& g = *impl_->graph;
  if (node < 0 || static_cast<std::size_t>(node) >= g.nodes().size()) {
    return core::InvalidArgumentError("router: no node " + std::to_string(node));
  }
  // Any incident edge will do: fraction 0 or 1 is the node itself.
  for (std::size_t i = 0; i < g.edges().size(); ++i) {
    const GraphEdge& e = g.edges()[i];
    if (e.from == node) return impl_->PointOn(static_cast<std::int32_t>(i), 0.0);
    if (e.to == node) return impl_->PointOn(static_cast<std::int32_t>(i), 1.0);
  }
  return core::InternalError("router: node without edges");
}

core::StatusOr<Route> Router::FindRoute(const EdgePoint& from, const EdgePoint& to, Search search,
                                        NoRouteReason* reason) const {
  const Impl& m = *impl_;
  if (reason != nullptr) *reason = NoRouteReason::kNone;
  const auto n_edges = static_cast<std::int32_t>(m.graph->edges().size());
  for (const EdgePoint* p : {&from, &to}) {
    if (p->edge < 0 || p->edge >= n_edges || !(p->fraction >= 0.0 && p->fraction <= 1.0)) {
      return core::InvalidArgumentError("router: edge point not on this graph");
    }
  }
  const std::int32_t c_from = m.Node(m.Edge(from.edge).from).component;
  const std::int32_t c_to = m.Node(m.Edge(to.edge).from).component;
  const auto& sizes = m.graph->component_sizes();
  if (c_from != c_to) {
    if (reason != nullptr) *reason = NoRouteReason::kDifferentComponents;
    return core::NotFoundError(
        "no route: start and goal are in different connected components of the routable graph "
        "(start: component " +
        std::to_string(c_from) + " of " + std::to_string(sizes[static_cast<std::size_t>(c_from)]) +
        " nodes, goal: component " + std::to_string(c_to) + " of " +
        std::to_string(sizes[static_cast<std::size_t>(c_to)]) + " nodes; " +
        std::to_string(sizes.size()) + " components)");
  }
  const bool astar = search == Search::kAStar;
  const Impl::Result r = m.Search(from, to, astar, true);
  if (!r.found) {
    // Searched again with nothing blocked, to tell blocked edges from one-way rules.
    const bool blocked = m.blocked_count > 0 && m.Search(from, to, astar, false).found;
    if (reason != nullptr) *reason = blocked ? NoRouteReason::kBlocked : NoRouteReason::kOneway;
    if (blocked) {
      return core::NotFoundError("no route: " + std::to_string(m.blocked_count) +
                                 " blocked edge(s) cut every path from start to goal");
    }
    return core::NotFoundError(
        "no route: start and goal are connected, but one-way rules leave no path from start to "
        "goal");
  }

  Route route;
  route.from = from;
  route.to = to;
  route.cost = r.cost;
  route.settled_nodes = r.settled;
  std::vector<std::pair<double, double>> poly;  // ENU corners
  std::vector<std::pair<double, double>> poly_ll;
  poly.emplace_back(from.x_m, from.y_m);
  poly_ll.emplace_back(from.lat_deg, from.lon_deg);
  auto add_part = [&](std::int32_t e, double fraction_len) {
    if (fraction_len <= 0.0) return;
    const GraphEdge& edge = m.Edge(e);
    route.length_m += fraction_len * edge.length_m;
    route.duration_s += fraction_len * edge.length_m / edge.speed_mps;
    if (route.edges.empty() || route.edges.back() != e) route.edges.push_back(e);
  };
  if (r.direct) {
    // An end exactly at a node is that node, passed by the route.
    const GraphEdge& e = m.Edge(from.edge);
    for (const EdgePoint* p : {&from, &to}) {
      if (p->fraction > 0.0 && p->fraction < 1.0) continue;
      const GraphNode& node = m.Node(p->fraction <= 0.0 ? e.from : e.to);
      if (!route.osm_nodes.empty() && route.osm_nodes.back() == node.osm_id) continue;
      route.osm_nodes.push_back(node.osm_id);
    }
    add_part(from.edge, std::abs(to.fraction - from.fraction));
  } else {
    const std::int32_t first = r.nodes.front();
    const GraphEdge& fe = m.Edge(from.edge);
    const double first_part = (first == fe.from && from.fraction < 1.0) ? from.fraction
                              : (first == fe.to && from.fraction > 0.0) ? 1.0 - from.fraction
                                                                        : 0.0;
    add_part(from.edge, first_part);
    for (std::size_t i = 0; i < r.nodes.size(); ++i) {
      const std::int32_t v = r.nodes[i];
      if (i > 0) {
        // The cheapest open arc between consecutive nodes is the one the search used.
        const std::int32_t u = r.nodes[i - 1];
        std::int32_t best = -1;
        for (const GraphArc& arc : m.graph->OutArcs(u)) {
          if (arc.to != v || (m.blocked_count > 0 && m.Blocked(arc.edge))) continue;
          if (best < 0 || m.Edge(arc.edge).cost < m.Edge(best).cost) best = arc.edge;
        }
        add_part(best, 1.0);
      }
      const GraphNode& node = m.Node(v);
      route.osm_nodes.push_back(node.osm_id);
      poly.emplace_back(node.x_m, node.y_m);
      poly_ll.emplace_back(node.lat_deg, node.lon_deg);
    }
    const std::int32_t last = r.nodes.back();
    const GraphEdge& te = m.Edge(to.edge);
    const double last_part = (last == te.from && to.fraction > 0.0) ? to.fraction
                             : (last == te.to && to.fraction < 1.0) ? 1.0 - to.fraction
                                                                    : 0.0;
    add_part(to.edge, last_part);
  }
  poly.emplace_back(to.x_m, to.y_m);
  poly_ll.emplace_back(to.lat_deg, to.lon_deg);

  const double spacing = m.options.waypoint_spacing_m;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    if (i > 0) {
      const auto [ax, ay] = poly[i - 1];
      const auto [bx, by] = poly[i];
      const double len = std::hypot(bx - ax, by - ay);
      if (len == 0.0) continue;
      const int pieces = static_cast<int>(std::ceil(len / spacing));
      for (int k = 1; k < pieces; ++k) {
        const double t = static_cast<double>(k) / pieces;
        RouteWaypoint w;
        w.x_m = ax + t * (bx - ax);
        w.y_m = ay + t * (by - ay);
        ToLatLon(w.x_m, w.y_m, &w.lat_deg, &w.lon_deg);
        route.waypoints.push_back(w);
      }
    }
    route.waypoints.push_back({poly[i].first, poly[i].second, poly_ll[i].first, poly_ll[i].second});
  }
  return route;
}

core::StatusOr<Route> Router::FindRoute(double from_lat_deg, double from_lon_deg, double to_lat_deg,
                                        double to_lon_deg, NoRouteReason* reason) const {
  auto from = Snap(from_lat_deg, from_lon_deg);
  if (!from.ok()) {
    return core::Status(from.status().code(), "start: " + from.status().message());
  }
  auto to = Snap(to_lat_deg, to_lon_deg);
  if (!to.ok()) return core::Status(to.status().code(), "goal: " + to.status().message());
  return FindRoute(*from, *to, Search::kAStar, reason);
}

core::Status Router::BlockEdge(std::int32_t edge) {
  if (edge < 0 || static_cast<std::size_t>(edge) >= impl_->blocked.size()) {
    return core::InvalidArgumentError("router: no edge " + std::to_string(edge));
  }
  auto& b = impl_->blocked[static_cast<std::size_t>(edge)];
  if (b == 0) ++impl_->blocked_count;
  b = 1;
  return core::Status::Ok();
}

core::Status Router::BlockEdgeBetween(std::int64_t osm_a, std::int64_t osm_b) {
  const std::int32_t e = impl_->graph->EdgeBetween(osm_a, osm_b);
  if (e < 0) {
    return core::NotFoundError("router: no routable edge between OSM nodes " +
                               std::to_string(osm_a) + " and " + std::to_string(osm_b));
  }
  return BlockEdge(e);
}

core::StatusOr<std::int32_t> Router::BlockEdgeNearXy(double x_m, double y_m) {
  auto p = SnapXy(x_m, y_m);
  if (!p.ok()) return p.status();
  AUTOPILOT_RETURN_IF_ERROR(BlockEdge(p->edge));
  return p->edge;
}

core::Status Router::UnblockEdge(std::int32_t edge) {
  if (edge < 0 || static_cast<std::size_t>(edge) >= impl_->blocked.size()) {
    return core::InvalidArgumentError("router: no edge " + std::to_string(edge));
  }
  auto& b = impl_->blocked[static_cast<std::size_t>(edge)];
  if (b != 0) --impl_->blocked_count;
  b = 0;
  return core::Status::Ok();
}

void Router::ClearBlocked() {
  std::fill(impl_->blocked.begin(), impl_->blocked.end(), 0);
  impl_->blocked_count = 0;
}

bool Router::IsBlocked(std::int32_t edge) const {
  return edge >= 0 && static_cast<std::size_t>(edge) < impl_->blocked.size() &&
         impl_->Blocked(edge);
}

int Router::blocked_count() const { return impl_->blocked_count; }

}  // namespace autopilot::mapping
