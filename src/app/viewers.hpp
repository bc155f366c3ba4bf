#pragma once
// What the autopilot shows its viewers: the channels the Foxglove server and the delivery page
// advertise, the robot's box for the Foxglove view, a client's JSON operator input into the
// operator channels, and the delivery page's start-up (its map, token, key and server).

#include <json/value.h>

#include <memory>
#include <string>
#include <vector>

#include "autopilot/config/app_config.hpp"
#include "autopilot/core/channel.hpp"
#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/estop_t.hpp"
#include "autopilot/operator_command_t.hpp"
#include "autopilot/telemetry/foxglove_server.hpp"
#include "web_console.hpp"

namespace autopilot::app {

// Every logged LCM channel and RUNTIME_STATS; the event-driven ones latched.
std::vector<telemetry::FoxgloveChannel> ViewerChannels();
telemetry::FoxgloveView::Options ViewOf(const config::VehicleConfig& v);
// The camera's topics: /camera/image (the newest colour frame) and /camera/road (the ENet road
// mask over the frame it was computed on), JPEG in camera_optical; each only where this run
// has its channel (DEPTH_IMAGE, ROAD_MASK). Encoded on the server's thread, when watched.
std::vector<telemetry::FoxgloveImageSource> CameraViews(const core::ChannelRegistry& registry);

// A client's JSON e-stop (ESTOP: engage, source) or command (OPERATOR_COMMAND: command,
// argument, counter, time_us, hmac) into the operator channels; "" when taken, else why not.
std::string OperatorInputFromJson(const std::string& topic, const Json::Value& m,
                                  const core::Clock& clock,
                                  core::FifoChannel<autopilot::estop_t>* estops,
                                  core::FifoChannel<autopilot::operator_command_t>* commands);

// At the end of a run: the delivery page's and the Foxglove server's counters on stderr (either
// may be null: not served).
void ReportViewers(const WebConsole* web, const telemetry::FoxgloveServer* foxglove);

struct WebServing {
  std::unique_ptr<WebConsole> console;
  std::unique_ptr<telemetry::FoxgloveServer> server;  // null: the port could not be bound
};
// The delivery page: the site's map, the token and key, its own Foxglove server with the page
// and its API on plain HTTP. A port in use is not fatal (no server, said on stderr); a bad token
// or key file is.
core::StatusOr<WebServing> StartWeb(const config::AppConfig& config, const core::Clock& clock,
                                    core::FifoChannel<autopilot::estop_t>* estops,
                                    core::FifoChannel<autopilot::operator_command_t>* commands);

}  // namespace autopilot::app
