#pragma once
// `autopilot sim --campaign N`: N seeded deliveries between named places of a site, each route
// min_route_m..max_route_m long, with `obstacles` boxes on it (beside its centre line,
// passable) and one GNSS outage, all drawn from the seed. A pure function of the site's files,
// the options and the seed (the same on every standard library).
// Units: metres, seconds of simulated time.

#include <cstdint>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/sim/faults.hpp"
#include "autopilot/sim/world.hpp"

namespace autopilot::sim {

struct CampaignOptions {
  double min_route_m = 15.0;       // [1, 1e4]
  double max_route_m = 90.0;       // [min_route_m, 1e4]
  int obstacles = 2;               // boxes placed on each route, [0, 20]
  double obstacle_height_m = 1.0;  // [0.05, 3]
  double gnss_outage_s = 4.0;      // one outage of this length per mission, 0 = none, [0, 60]
  // Each mission's timeout, in place of the delivery's own (the runner's, not PlanCampaign's),
  // s, [1, 1e5].
  double mission_timeout_s = 120.0;
  // ... or, for a longer route, this long per metre of it (4 s/m: the route driven at 0.25 m/s,
  // the supervisor's degraded crawl where GNSS is weak beside tall buildings), s/m, [0, 100].
  double timeout_per_route_m_s = 4.0;
  core::Status Validate() const;
};

struct CampaignMission {
  std::string start_place;
  std::string goal_place;
  double route_length_m = 0.0;
  std::vector<PlacedBox> boxes;
  double gnss_outage_from_s = -1.0;
  double gnss_outage_for_s = 0.0;
  FaultSchedule fault;  // PlanCampaign's `fault`, drawn for this mission (FaultKind::kNone: none)
};

// NotFound when the site has fewer than two named places or fewer than `count` pairs with a
// route of the wanted length. `fault` is drawn into each mission from its own stream (the
// missions are the same for every fault).
core::StatusOr<std::vector<CampaignMission>> PlanCampaign(const std::string& site_path,
                                                          const CampaignOptions& options, int count,
                                                          std::uint64_t seed,
                                                          FaultKind fault = FaultKind::kNone);

}  // namespace autopilot::sim
