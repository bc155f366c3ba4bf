#pragma once
// The web page for the people who send deliveries (`[web]`): served by the autopilot beside its
// Foxglove WebSocket (the page is a client of that protocol for the live view), with the site's
// own map as GeoJSON (no tile server) and a small API:
//
//   GET  /                 the page (web/index.html, embedded at build time)
//   GET  /leaflet/...      Leaflet from Debian's libjs-leaflet (/usr/share/javascript/leaflet)
//   GET  /api/site         the site: buildings, ways and named places as GeoJSON, its origin
//   POST /api/goal         {"goal": "Main Building" | "lat,lon"}: needs the operator's token
//   POST /api/estop        {"engage": true}: always taken; a release ({"engage": false}) and
//   POST /api/resume       resuming after it need the token
//
// The page holds no key: the token (a file only the operator can read, web.token_file) is
// exchanged here for commands signed with the robot's operator key (safety.operator_key_file),
// which the supervisor verifies as it verifies any command; a request without the right token
// is refused (401) and counted. Thread safety: Handle() from the server thread only.

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "autopilot/core/channel.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/estop_t.hpp"
#include "autopilot/mapping/routing_map.hpp"
#include "autopilot/operator_command_t.hpp"
#include "autopilot/safety/operator_commands.hpp"
#include "autopilot/telemetry/foxglove_server.hpp"

namespace autopilot::app {

struct WebConsoleOptions {
  std::string token_file;         // "" = no goal can be sent (the page says so)
  std::string operator_key_file;  // "" = the same
  std::string leaflet_dir = "/usr/share/javascript/leaflet";
};

struct WebConsoleCounters {
  std::int64_t goals = 0;     // signed and queued
  std::int64_t estops = 0;    // e-stops engaged from the page
  std::int64_t refused = 0;   // requests without the right token (401)
};

class WebConsole {
 public:
  // Reads the site's map for the page; the token and key files are read here (an unreadable one
  // is an error, a missing setting leaves sending off).
  static core::StatusOr<std::unique_ptr<WebConsole>> Create(
      const WebConsoleOptions& options, const mapping::RoutingMap& map,
      const mapping::GeoOrigin& origin, const core::Clock& clock,
      core::FifoChannel<autopilot::estop_t>* estops,
      core::FifoChannel<autopilot::operator_command_t>* commands);

  telemetry::WebResponse Handle(const telemetry::WebRequest& request);
  WebConsoleCounters counters() const;

 private:
  WebConsole() = default;
  telemetry::WebResponse Command(const std::string& command, const std::string& argument);
  bool Authorised(const telemetry::WebRequest& request) const;

  WebConsoleOptions options_;
  std::string site_geojson_;
  std::string token_;
  std::optional<safety::HmacKey> key_;
  const core::Clock* clock_ = nullptr;
  core::FifoChannel<autopilot::estop_t>* estops_ = nullptr;
  core::FifoChannel<autopilot::operator_command_t>* commands_ = nullptr;
  std::int64_t last_counter_ = 0;
  std::atomic<std::int64_t> goals_{0}, estops_count_{0}, refused_{0};
};

}  // namespace autopilot::app
