#pragma once
// Everything the autopilot process reads from its config file, read strictly once at start.

#include <map>
#include <string>
#include <vector>

#include "autopilot/control/drive_gate.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/telemetry/lcm_sink.hpp"
#include "autopilot/telemetry/telemetry_task.hpp"

namespace autopilot::app {

struct TaskOverride {
  int priority = 0;
  int cpu = -1;
};

struct AppConfig {
  std::string path;
  telemetry::LcmSinkOptions sink;
  telemetry::TelemetryOptions telemetry;
  control::DriveGateOptions drive_gate;
  // [tasks.<name>] priority / cpu, for the tasks of `table` only.
  std::map<std::string, TaskOverride> tasks;
};

// Reads `path`; the [tasks.*] tables may name only tasks of `table`. Every error names the
// key, the file and the line.
core::StatusOr<AppConfig> LoadAppConfig(const std::string& path,
                                        const std::vector<core::TaskSpec>& table);

}  // namespace autopilot::app
