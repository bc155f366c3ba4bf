#include "fleet_link.hpp"

#include <cstdio>

#include "autopilot/config/channels.hpp"
#include "autopilot/core/wall_clock.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/mission_state_t.hpp"
#include "autopilot/pose_estimate_t.hpp"
#include "autopilot/safety_status_t.hpp"

namespace autopilot::app {

using namespace autopilot::config;

void FleetLink::Close() {
  if (!link || !node) return;
  link->Close({identity.Topic("connection"), node->ConnectionMessage("OFFLINE"), 1, true}, 1.0);
  const fleet::FleetCounters c = node->counters();
  const fleet::MqttCounters m = link->counters();
  std::fprintf(stderr,
               "fleet: orders %lld accepted, %lld updated, %lld repeated, %lld rejected, %lld "
               "completed; %lld instant actions, %lld messages refused; mqtt %lld sessions, "
               "%lld connect failures, %lld lost, %lld sent, %lld dropped%s%s\n",
               static_cast<long long>(c.orders_accepted), static_cast<long long>(c.orders_updated),
               static_cast<long long>(c.orders_repeated), static_cast<long long>(c.orders_rejected),
               static_cast<long long>(c.orders_completed),
               static_cast<long long>(c.instant_actions),
               static_cast<long long>(c.messages_refused), static_cast<long long>(m.connects),
               static_cast<long long>(m.connect_failures), static_cast<long long>(m.disconnects),
               static_cast<long long>(m.published), static_cast<long long>(m.dropped),
               m.last_error.empty() ? "" : "; last error: ", m.last_error.c_str());
}

core::StatusOr<std::unique_ptr<FleetLink>> StartFleet(
    const config::AppConfig& config, const std::string& site_name,
    const mapping::RoutingMap& routing, const core::ChannelRegistry& registry,
    core::FifoChannel<autopilot::estop_t>* estops,
    core::FifoChannel<autopilot::operator_command_t>* commands,
    std::optional<safety::HmacKey> key) {
  const FleetConfig& f = config.fleet;
  // Topic levels: no MQTT wildcards or separators (a serial "+" would subscribe to every robot).
  for (const auto& [name, value] :
       {std::pair{"fleet.interface", f.interface_name}, {"fleet.manufacturer", f.manufacturer},
        {"fleet.serial", f.serial}}) {
    if (value.empty() || value.find_first_of("+#/") != std::string::npos) {
      return core::InvalidArgumentError(config.path + ": " + name + " '" + value +
                                        "' must be a non-empty MQTT topic level (no + # /)");
    }
  }
  auto out = std::make_unique<FleetLink>();
  out->identity.interface_name = f.interface_name;
  out->identity.manufacturer = f.manufacturer;
  out->identity.serial_number = f.serial;

  fleet::FleetNodeOptions o;
  o.identity = out->identity;
  o.map_id = site_name;
  o.state_period_s = f.state_period_s;
  o.battery_empty_v = config.supervisor.battery_critical_v;
  o.battery_full_v = f.battery_full_v;
  o.vehicle.series_description = "campus delivery robot (autopilot)";
  o.vehicle.length_m = config.vehicle.length_m;
  o.vehicle.width_m = config.vehicle.width_m;
  o.vehicle.speed_max_mps = config.vehicle.max_speed_mps;

  fleet::FleetNodeChannels c;
  c.pose = registry.FindLatest<autopilot::pose_estimate_t>(kPoseEstimate);
  c.mission = registry.FindLatest<autopilot::mission_state_t>(kMissionState);
  c.safety = registry.FindLatest<autopilot::safety_status_t>(kSafetyStatus);
  c.mega = registry.FindLatest<autopilot::mega_state_t>(kMegaState);
  c.estops = estops;
  c.commands = commands;

  // A node's target: its nodePosition in the site's frame, as lat,lon; else its nodeId, a place.
  const mapping::RoutingMap* map = &routing;
  fleet::TargetOf target_of = [map](const fleet::Node& n) -> fleet::GoalTarget {
    if (n.position) {
      double lat = 0.0, lon = 0.0;
      map->router->ToLatLon(n.position->x, n.position->y, &lat, &lon);
      char ll[64];
      std::snprintf(ll, sizeof(ll), "%.8f,%.8f", lat, lon);
      return {ll, ""};
    }
    auto ll = mapping::ResolveGoal(*map->places, n.node_id);
    if (!ll.ok()) return {"", "unknown place '" + n.node_id + "': " + ll.status().message()};
    return {n.node_id, ""};
  };

  fleet::MqttOptions mo;
  mo.host = f.host;
  mo.port = f.port;
  mo.client_id = f.serial;
  mo.ca_file = f.ca_file;
  mo.cert_file = f.cert_file;
  mo.key_file = f.key_file;
  mo.credentials_file = f.credentials_file;
  mo.insecure = f.insecure;
  mo.keepalive_s = f.keepalive_s;
  mo.outbox_messages = static_cast<std::size_t>(f.outbox_messages);
  mo.subscriptions = {out->identity.Topic("order"), out->identity.Topic("instantActions")};
  mo.will_topic = out->identity.Topic("connection");
  mo.will_payload = fleet::ConnectionJson(out->identity, 0, core::UnixNowUs(), "CONNECTIONBROKEN");
  auto link = fleet::MqttLink::Start(mo);
  if (!link.ok()) return core::InvalidArgumentError(config.path + ": [fleet]: " + link.status().message());
  out->link = std::move(link).value();
  fleet::MqttLink* l = out->link.get();
  fleet::FleetTransport t;
  t.publish = [l](fleet::MqttMessage m) { return l->Publish(std::move(m)); };
  t.take = [l] { return l->Take(); };
  t.sessions = [l] { return l->counters().connects; };
  auto node = fleet::FleetNode::Create(o, std::move(key), c, std::move(t), std::move(target_of),
                                       &core::UnixNowUs);
  if (!node.ok()) return core::InvalidArgumentError(config.path + ": [fleet]: " + node.status().message());
  out->node = std::move(node).value();
  std::fprintf(stderr, "fleet: %s:%d as %s (%s)\n", f.host.c_str(), f.port,
               out->identity.Topic("").c_str(), f.ca_file.empty() ? "no TLS" : "TLS");
  return out;
}

}  // namespace autopilot::app
