#pragma once
// config/sim.toml as a module's node test reads it. The task table is the app's; the config's
// [tasks.*] tables may name only its rows, so the rows sim.toml and robot.toml have tables for
// stand in for it.

#include <string>
#include <vector>

#include "autopilot/config/app_config.hpp"
#include "autopilot/config/channels.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"

namespace autopilot::testing {

inline const std::string& SimConfigPath() {
  static const std::string path = std::string(AUTOPILOT_SOURCE_DIR) + "/config/sim.toml";
  return path;
}

inline core::StatusOr<config::AppConfig> LoadSimConfig() {
  core::TaskSpec gate, telemetry;
  gate.name = config::kDriveGateTask;
  telemetry.name = config::kTelemetryTask;
  return config::LoadAppConfig(SimConfigPath(), {gate, telemetry});
}

}  // namespace autopilot::testing
