#pragma once
// Everything the autopilot process reads from its config file, read strictly once at start.

#include <map>
#include <string>
#include <vector>

#include "autopilot/control/drive_gate.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/safety/input_check.hpp"
#include "autopilot/safety/supervisor.hpp"
#include "autopilot/sim/simulation.hpp"
#include "autopilot/telemetry/lcm_sink.hpp"
#include "autopilot/telemetry/telemetry_task.hpp"

namespace autopilot::app {

struct TaskOverride {
  int priority = 0;
  int cpu = -1;
};

// One segment of the simulator's scripted test command: hold this for `duration_s`.
struct ScriptSegment {
  double duration_s = 0.0;
  double speed_mps = 0.0;
  double steering_rad = 0.0;
};

// A serial device of the robot.
struct SerialDeviceConfig {
  std::string port;
  int baud = 0;
};

// Where the GNSS bytes come from on the robot: "serial", "tcp" (a phone streaming NMEA) or "udp".
struct GnssSourceConfig {
  std::string kind = "serial";
  std::string port = "/dev/ttyACM0";
  int baud = 38400;
  std::string host = "127.0.0.1";
  int net_port = 10110;
};

struct AppConfig {
  std::string path;
  // sim
  sim::SimulationOptions sim;
  std::vector<ScriptSegment> script;
  // run
  SerialDeviceConfig lidar{"/dev/ttyUSB0", 128000};
  SerialDeviceConfig link{"/dev/ttyACM1", 500000};
  GnssSourceConfig gnss;
  // both
  safety::InputCheckOptions safety;
  safety::SupervisorOptions supervisor;
  std::string operator_key_file;  // HMAC key of operator commands; "" = none accepted
  std::string site_path;          // the site's settings (origin of the ENU frame)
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
