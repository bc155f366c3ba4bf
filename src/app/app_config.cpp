#include "app_config.hpp"

#include "autopilot/core/config.hpp"

namespace autopilot::app {

core::StatusOr<AppConfig> LoadAppConfig(const std::string& path,
                                        const std::vector<core::TaskSpec>& table) {
  auto file = core::ConfigFile::Load(path);
  if (!file.ok()) return file.status();
  core::ConfigReader r(*file);
  AppConfig c;
  c.path = path;

  r.Read("telemetry.lcm_url", &c.sink.lcm_url);
  r.Read("telemetry.log_flush_period_s", &c.sink.log_flush_period_s, 0.01, 60.0);
  r.Read("telemetry.stats_period_s", &c.telemetry.stats_period_s, 0.1, 60.0);

  r.Read("drive_gate.command_timeout_s", &c.drive_gate.command_timeout_s, 0.001, 1.0);
  r.Read("drive_gate.safety_timeout_s", &c.drive_gate.safety_timeout_s, 0.001, 1.0);
  r.Read("drive_gate.max_speed_mps", &c.drive_gate.max_speed_mps, 0.01, 5.0);
  r.Read("drive_gate.max_steering_rad", &c.drive_gate.max_steering_rad, 0.01, 1.0);

  for (const core::TaskSpec& spec : table) {
    TaskOverride o{spec.priority, spec.cpu};
    const std::string prefix = "tasks." + spec.name + ".";
    r.Read(prefix + "priority", &o.priority, 0, 99);
    // A CPU this machine lacks is a scheduling warning at start, not a config error: the same
    // robot config is checked on developer machines with fewer cores.
    r.Read(prefix + "cpu", &o.cpu, -1, 63);
    c.tasks[spec.name] = o;
  }
  AUTOPILOT_RETURN_IF_ERROR(r.Finish());
  return c;
}

}  // namespace autopilot::app
