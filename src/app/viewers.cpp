#include "viewers.hpp"

#include <cstdio>
#include <numbers>

#include "autopilot/config/channels.hpp"
#include "autopilot/mapping/routing_map.hpp"
#include "autopilot/perception/camera_frames.hpp"
#include "autopilot/perception/camera_jpeg.hpp"
#include "autopilot/sim/site.hpp"

namespace autopilot::app {

using namespace autopilot::config;

std::vector<telemetry::FoxgloveChannel> ViewerChannels() {
  std::vector<telemetry::FoxgloveChannel> channels;
  for (const core::ChannelSpec& c : config::ChannelTable()) {
    if (c.logged) channels.push_back({c.name, c.type, c.nominal_rate_hz == 0.0});
  }
  channels.push_back({telemetry::kRuntimeStatsChannel, "autopilot.runtime_stats_t", false});
  return channels;
}

telemetry::FoxgloveView::Options ViewOf(const config::VehicleConfig& v) {
  telemetry::FoxgloveView::Options o;
  o.length_m = v.length_m;
  o.width_m = v.width_m;
  o.rear_overhang_m = v.rear_overhang_m;
  o.lidar_x_m = v.lidar_x_m;
  o.camera_x_m = v.camera_x_m;
  o.camera_z_m = v.camera_z_m;
  o.camera_pitch_rad = v.camera_pitch_deg * std::numbers::pi / 180.0;
  o.gnss_x_m = v.gnss_antenna_x_m;
  o.gnss_y_m = v.gnss_antenna_y_m;
  o.gnss_z_m = v.gnss_antenna_z_m;
  return o;
}

std::vector<telemetry::FoxgloveImageSource> CameraViews(const core::ChannelRegistry& registry) {
  std::vector<telemetry::FoxgloveImageSource> out;
  if (const auto* frames = registry.FindLatest<perception::DepthFrame>(kDepthImage)) {
    out.push_back({"/camera/image", "camera_optical",
                   [frames](core::TimeUs after_us) -> std::optional<telemetry::FoxgloveImage> {
                     const auto f = frames->Latest();
                     if (!f || f->payload.time_us <= after_us || f->payload.rgb.empty())
                       return std::nullopt;
                     const perception::DepthFrame& d = f->payload;
                     return telemetry::FoxgloveImage{
                         d.time_us, "jpeg", perception::EncodeJpeg(d.width, d.height, d.rgb)};
                   }});
  }
  if (const auto* masks = registry.FindLatest<perception::RoadMask>(kRoadMask)) {
    out.push_back({"/camera/road", "camera_optical",
                   [masks](core::TimeUs after_us) -> std::optional<telemetry::FoxgloveImage> {
                     const auto m = masks->Latest();
                     if (!m || m->payload.time_us <= after_us) return std::nullopt;
                     const perception::RoadMask& r = m->payload;
                     return telemetry::FoxgloveImage{
                         r.time_us, "jpeg",
                         perception::EncodeJpeg(r.width, r.height,
                                                perception::TintRoad(r.width, r.height, r.rgb,
                                                                     r.mask))};
                   }});
  }
  return out;
}

std::string OperatorInputFromJson(const std::string& topic, const Json::Value& m,
                                  const core::Clock& clock,
                                  core::FifoChannel<autopilot::estop_t>* estops,
                                  core::FifoChannel<autopilot::operator_command_t>* commands) {
  if (estops == nullptr || commands == nullptr) return "not ready for operator input yet";
  if (topic == kEstop) {
    if (!m["engage"].isBool()) return "needs \"engage\": true or false";
    autopilot::estop_t e{};
    e.engage = m["engage"].asBool();
    e.source = "foxglove:" + (m["source"].isString() ? m["source"].asString() : "client");
    estops->Publish(clock.NowUs(), e);
    return "";
  }
  if (topic == kOperatorCommand) {
    for (const char* k : {"command", "hmac"}) {
      if (!m[k].isString()) return std::string("needs \"") + k + "\" (string)";
    }
    for (const char* k : {"counter", "time_us"}) {
      if (!m[k].isIntegral()) return std::string("needs \"") + k + "\" (integer)";
    }
    autopilot::operator_command_t c{};
    c.command = m["command"].asString();
    c.argument = m["argument"].isString() ? m["argument"].asString() : "";
    c.counter = m["counter"].asInt64();
    c.time_us = m["time_us"].asInt64();
    c.hmac = m["hmac"].asString();
    commands->Publish(clock.NowUs(), c);  // authenticated (or refused) by the supervisor
    return "";
  }
  return "only ESTOP and OPERATOR_COMMAND are taken from clients";
}

void ReportViewers(const WebConsole* web, const telemetry::FoxgloveServer* foxglove) {
  if (web != nullptr) {
    const WebConsoleCounters c = web->counters();
    std::fprintf(stderr, "web: %lld goals sent, %lld e-stops, %lld refused (no or a wrong token)\n",
                 static_cast<long long>(c.goals), static_cast<long long>(c.estops),
                 static_cast<long long>(c.refused));
  }
  if (foxglove != nullptr) {
    const telemetry::FoxgloveServerCounters c = foxglove->counters();
    std::fprintf(stderr,
                 "foxglove: %lld clients, %lld messages sent, %lld dropped for slow clients, "
                 "%lld above max_rate_hz, %lld events lost behind; %lld messages from clients "
                 "taken, %lld refused\n",
                 static_cast<long long>(c.connections), static_cast<long long>(c.sent),
                 static_cast<long long>(c.client_dropped), static_cast<long long>(c.throttled),
                 static_cast<long long>(c.queue_dropped), static_cast<long long>(c.client_messages),
                 static_cast<long long>(c.client_refused));
  }
}

core::StatusOr<WebServing> StartWeb(const config::AppConfig& config, const core::Clock& clock,
                                    core::FifoChannel<autopilot::estop_t>* estops,
                                    core::FifoChannel<autopilot::operator_command_t>* commands) {
  auto site = sim::LoadSite(config.site_path);
  if (!site.ok()) return site.status();
  const mapping::GeoOrigin origin{site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m};
  auto map = mapping::LoadRoutingMap(site->map_path, origin, site->route);
  if (!map.ok()) return map.status();
  WebConsoleOptions wo;
  wo.token_file = config.web.token_file;
  wo.operator_key_file = config.operator_key_file;
  auto console = WebConsole::Create(wo, **map, origin, clock, estops, commands);
  if (!console.ok()) {
    return core::InvalidArgumentError(config.path + ": [web]: " + console.status().message());
  }
  WebServing out;
  out.console = std::move(console).value();
  telemetry::FoxgloveServerOptions so = config.foxglove;
  so.enabled = true;
  so.bind = config.web.bind;
  so.port = config.web.port;
  WebConsole* web = out.console.get();
  auto server = telemetry::FoxgloveServer::Start(
      so, ViewerChannels(), ViewOf(config.vehicle),
      {nullptr, [web](const telemetry::WebRequest& q) { return web->Handle(q); }, {}});
  if (!server.ok()) {
    std::fprintf(stderr, "web: not serving: %s (web.port, or --web-port)\n",
                 server.status().message().c_str());
    return out;
  }
  out.server = std::move(server).value();
  std::fprintf(stderr, "web: http://%s:%d/\n", config.web.bind.c_str(), out.server->port());
  return out;
}

}  // namespace autopilot::app
