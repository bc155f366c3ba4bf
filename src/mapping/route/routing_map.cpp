#include "autopilot/mapping/routing_map.hpp"

#include <cmath>

#include "autopilot/mapping/route_tool.hpp"

namespace autopilot::mapping {

core::StatusOr<std::unique_ptr<RoutingMap>> LoadRoutingMap(const std::string& map_path,
                                                           const GeoOrigin& origin,
                                                           const RouteProfile& profile) {
  auto r = std::make_unique<RoutingMap>();
  auto map = LoadOsmFile(map_path);
  if (!map.ok()) return map.status();
  r->map = std::move(map).value();
  auto graph = RouteGraph::Build(r->map, profile, origin);
  if (!graph.ok()) return graph.status();
  r->graph = std::make_unique<RouteGraph>(std::move(graph).value());
  auto router = Router::Create(*r->graph, Router::Options{});
  if (!router.ok()) return router.status();
  r->router.emplace(std::move(router).value());
  auto places = PlaceIndex::Build(r->map, PlaceIndex::Options{});
  if (!places.ok()) return places.status();
  r->places.emplace(std::move(places).value());
  return r;
}

core::StatusOr<std::pair<double, double>> ResolveGoal(const PlaceIndex& places,
                                                      const std::string& goal) {
  if (const auto ll = ParseLatLon(goal)) {
    if (!(std::abs(ll->first) <= 90.0 && std::abs(ll->second) <= 180.0))
      return core::InvalidArgumentError("goal '" + goal + "': latitude or longitude out of range");
    return *ll;
  }
  auto p = places.Resolve(goal);
  if (!p.ok()) return p.status();
  return std::pair<double, double>{(*p)->lat_deg, (*p)->lon_deg};
}

std::vector<Eigen::Vector2d> RouteXy(const Route& route) {
  std::vector<Eigen::Vector2d> xy;
  for (const auto& w : route.waypoints) {
    const Eigen::Vector2d p(w.x_m, w.y_m);
    if (xy.empty() || (p - xy.back()).norm() > 1e-3) xy.push_back(p);
  }
  return xy;
}

double PolylineLength(const std::vector<Eigen::Vector2d>& line) {
  double l = 0.0;
  for (std::size_t i = 1; i < line.size(); ++i) l += (line[i] - line[i - 1]).norm();
  return l;
}

void PointAtArc(const std::vector<Eigen::Vector2d>& line, double s, Eigen::Vector2d* p,
                Eigen::Vector2d* dir) {
  *p = line.empty() ? Eigen::Vector2d::Zero() : line.front();
  *dir = Eigen::Vector2d::UnitX();
  for (std::size_t i = 1; i < line.size(); ++i) {
    const Eigen::Vector2d d = line[i] - line[i - 1];
    const double len = d.norm();
    if (len <= 1e-9) continue;
    *dir = d / len;
    if (s <= len) {
      *p = line[i - 1] + *dir * s;
      return;
    }
    s -= len;
    *p = line[i];
  }
}

}  // namespace autopilot::mapping
