#pragma once
// The fleet link's start-up (`[fleet]`): the MQTT client (TLS, credentials, the last will, the
// order and instantActions subscriptions) and the fleet row's node, whose goals are the site's
// places or nodePositions in its map frame (converted to lat,lon for the mission).

#include <memory>
#include <optional>

#include "autopilot/config/app_config.hpp"
#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/fleet/fleet_node.hpp"
#include "autopilot/fleet/mqtt_link.hpp"
#include "autopilot/mapping/routing_map.hpp"
#include "autopilot/safety/operator_commands.hpp"

namespace autopilot::app {

struct FleetLink {
  fleet::Identity identity;
  std::unique_ptr<fleet::MqttLink> link;
  std::unique_ptr<fleet::FleetNode> node;
  // Connection OFFLINE, then a clean disconnect (no last will), at most 1 s; then the link's
  // and the node's counters on stderr (the `fleet: orders ...` line).
  void Close();
};

// `routing`: the site's map, which outlives the link. A bad TLS or credentials file is an error
// here; a broker that cannot be reached is not (the link keeps trying, counted).
core::StatusOr<std::unique_ptr<FleetLink>> StartFleet(
    const config::AppConfig& config, const std::string& site_name,
    const mapping::RoutingMap& routing, const core::ChannelRegistry& registry,
    core::FifoChannel<autopilot::estop_t>* estops,
    core::FifoChannel<autopilot::operator_command_t>* commands,
    std::optional<safety::HmacKey> key);

}  // namespace autopilot::app
