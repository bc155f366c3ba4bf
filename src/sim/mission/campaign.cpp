#include "autopilot/sim/campaign.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "autopilot/mapping/routing_map.hpp"
#include "autopilot/sim/site.hpp"
#include "autopilot/sim/world.hpp"
#include "uniform.hpp"

namespace autopilot::sim {
namespace {

using Vec2 = Eigen::Vector2d;


bool In(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

}  // namespace

core::Status CampaignOptions::Validate() const {
  const auto bad = [](const std::string& what) {
    return core::InvalidArgumentError("sim::CampaignOptions: " + what);
  };
  if (!In(min_route_m, 1.0, 1e4)) return bad("min_route_m must be in [1, 1e4]");
  if (!In(max_route_m, min_route_m, 1e4)) return bad("max_route_m must be in [min_route_m, 1e4]");
  if (obstacles < 0 || obstacles > 20) return bad("obstacles must be in [0, 20]");
  if (!In(obstacle_height_m, 0.05, 3.0)) return bad("obstacle_height_m must be in [0.05, 3]");
  if (!In(gnss_outage_s, 0.0, 60.0)) return bad("gnss_outage_s must be in [0, 60]");
  if (!In(mission_timeout_s, 1.0, 1e5)) return bad("mission_timeout_s must be in [1, 1e5]");
  if (!In(timeout_per_route_m_s, 0.0, 100.0))
    return bad("timeout_per_route_m_s must be in [0, 100]");
  return core::Status::Ok();
}

core::StatusOr<std::vector<CampaignMission>> PlanCampaign(const std::string& site_path,
                                                          const CampaignOptions& nav, int count,
                                                          std::uint64_t seed, FaultKind fault) {
  AUTOPILOT_RETURN_IF_ERROR(nav.Validate());
  auto site = LoadSite(site_path);
  if (!site.ok()) return site.status();
  auto routing = mapping::LoadRoutingMap(
      site->map_path, {site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m},
      site->route);
  if (!routing.ok()) return routing.status();
  auto world = World::FromOsmFile(site->map_path, WorldOptionsFromSite(*site, seed));
  if (!world.ok()) return world.status();
  // Candidate places: named, found by the simulator (start) and the place index (goal).
  std::vector<std::string> names;
  for (const Place& p : world->places()) {
    if (p.name.empty() || !(*routing)->places->Resolve(p.name).ok()) continue;
    if (std::find(names.begin(), names.end(), p.name) == names.end()) names.push_back(p.name);
  }
  if (names.size() < 2) return core::NotFoundError("the site has fewer than two named places");
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ULL + 6);
  std::vector<CampaignMission> out;
  mapping::Router& router = *(*routing)->router;
  for (int attempt = 0; static_cast<int>(out.size()) < count && attempt < 2000 * count; ++attempt) {
    const std::string& a = names[rng() % names.size()];
    const std::string& b = names[rng() % names.size()];
    if (a == b) continue;
    // Each pair once while fresh pairs are still being found.
    if (attempt < 1000 * count &&
        std::any_of(out.begin(), out.end(), [&](const CampaignMission& o) {
          return o.start_place == a && o.goal_place == b;
        })) {
      continue;
    }
    const auto start = world->FindPlace(a);
    auto goal = mapping::ResolveGoal(*(*routing)->places, b);
    if (!start || !goal.ok()) continue;
    const Point2 sp = start->entrance.value_or(start->position);
    auto from = router.SnapXy(sp.x_m, sp.y_m);
    auto to = router.Snap(goal->first, goal->second);
    if (!from.ok() || !to.ok()) continue;
    auto route = router.FindRoute(*from, *to);
    if (!route.ok()) continue;
    if (route->length_m < nav.min_route_m || route->length_m > nav.max_route_m) continue;
    CampaignMission m;
    m.start_place = a;
    m.goal_place = b;
    m.route_length_m = route->length_m;
    const std::vector<Vec2> xy = mapping::RouteXy(*route);
    const double len = mapping::PolylineLength(xy);
    // Boxes beside the centre line, at least 6 m from either end and from each other, each with
    // a passage of kPassageM beside it clear of buildings and parked things: an obstacle to
    // drive around. (A way drawn along a building's wall leaves no such room beside a box: there
    // the box would block the way, a different test.)
    constexpr double kPassageM = 1.0;
    constexpr double kBoxM = 0.4;
    std::vector<double> at;
    for (int k = 0; k < nav.obstacles; ++k) {
      for (int tries = 0; tries < 20; ++tries) {
        if (len < 14.0) break;
        const double s = UniformIn(&rng, 6.0, len - 6.0);
        if (std::any_of(at.begin(), at.end(), [&](double o) { return std::abs(o - s) < 6.0; }))
          continue;
        Vec2 p, dir;
        mapping::PointAtArc(xy, s, &p, &dir);
        const Vec2 n(-dir.y(), dir.x());
        const double yaw = std::atan2(dir.y(), dir.x());
        const double side = (rng() & 1) != 0 ? 1.0 : -1.0;
        const Vec2 c = p + n * (side * UniformIn(&rng, 0.4, 0.55));
        const Vec2 passage = c - n * (side * (0.5 * kBoxM + 0.5 * kPassageM));
        if (world->FootprintCollides(passage.x(), passage.y(), yaw, 3.0 * kBoxM, kPassageM)
                .collides) {
          continue;
        }
        at.push_back(s);
        PlacedBox box;
        box.x_m = c.x();
        box.y_m = c.y();
        box.yaw_rad = yaw;
        box.length_m = kBoxM;
        box.width_m = kBoxM;
        box.height_m = nav.obstacle_height_m;
        m.boxes.push_back(box);
        break;
      }
    }
    if (nav.gnss_outage_s > 0) {
      m.gnss_outage_from_s = UniformIn(&rng, 12.0, 25.0);
      m.gnss_outage_for_s = nav.gnss_outage_s;
    }
    m.fault = DrawFault(fault, m.route_length_m, xy, *world,
                        seed * 1000 + static_cast<std::uint64_t>(out.size()));
    out.push_back(std::move(m));
  }
  if (static_cast<int>(out.size()) < count) {
    return core::NotFoundError("only " + std::to_string(out.size()) +
                               " place pairs have a route of " + std::to_string(nav.min_route_m) +
                               ".." + std::to_string(nav.max_route_m) + " m");
  }
  return out;
}

}  // namespace autopilot::sim
