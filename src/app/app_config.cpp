#include "app_config.hpp"

#include <cmath>
#include <filesystem>
#include <sstream>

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
  // Paths in the config are relative to the config file's folder.
  const std::filesystem::path base = std::filesystem::path(path).parent_path();
  const auto resolve = [&](const std::string& p) {
    return p.empty() || std::filesystem::path(p).is_absolute()
               ? p
               : (base / p).lexically_normal().string();
  };
  c.site_path = "../maps/campus/site.toml";
  r.Read("site.settings", &c.site_path);
  c.site_path = resolve(c.site_path);

  sim::SimulationOptions& so = c.sim;
  so.site_path = c.site_path;
  so.start_place = "Hale Library";
  r.Read("sim.start_place", &so.start_place);
  r.Read("sim.gnss_rate_hz", &so.gnss_rate_hz, 1.0, 10.0);
  r.Read("sim.gnss_baud", &so.gnss_baud, 4800, 921600);
  r.Read("sim.gnss_time_to_first_fix_s", &so.gnss.time_to_first_fix_s, 0.0, 3600.0);
  so.gnss.time_known_s = std::min(so.gnss.time_known_s, so.gnss.time_to_first_fix_s);
  r.Read("sim.lidar_scan_frequency_hz", &so.lidar.scan_frequency_hz, 5.0, 12.0);
  r.Read("sim.faults.lidar_silent_from_s", &so.faults.lidar_silent_from_s, -1.0, 1e7);
  r.Read("sim.faults.lidar_silent_for_s", &so.faults.lidar_silent_for_s, 0.0, 1e7);
  r.Read("sim.faults.lidar_garbage_bytes_per_s", &so.faults.lidar_garbage_bytes_per_s, 0.0, 1e5);
  r.Read("sim.faults.link_silent_from_s", &so.faults.link_silent_from_s, -1.0, 1e7);
  r.Read("sim.faults.link_silent_for_s", &so.faults.link_silent_for_s, 0.0, 1e7);
  r.Read("sim.faults.link_garbage_bytes_per_s", &so.faults.link_garbage_bytes_per_s, 0.0, 1e5);
  r.Read("sim.faults.imu_freeze_from_s", &so.mega.imu_freeze_from_s, -1.0, 1e7);
  r.Read("sim.faults.imu_freeze_for_s", &so.mega.imu_freeze_for_s, 0.0, 1e7);
  r.Read("sim.faults.gnss_silent_from_s", &so.gnss.faults.silent_from_s, -1.0, 1e7);
  r.Read("sim.faults.gnss_silent_for_s", &so.gnss.faults.silent_for_s, 0.0, 1e7);
  r.Read("sim.faults.gnss_freeze_from_s", &so.gnss.faults.freeze_from_s, -1.0, 1e7);
  r.Read("sim.faults.gnss_freeze_for_s", &so.gnss.faults.freeze_for_s, 0.0, 1e7);
  r.Read("sim.faults.gnss_jump_at_s", &so.gnss.faults.jump_at_s, -1.0, 1e7);
  r.Read("sim.faults.gnss_jump_east_m", &so.gnss.faults.jump_east_m, -1e4, 1e4);
  r.Read("sim.faults.gnss_jump_north_m", &so.gnss.faults.jump_north_m, -1e4, 1e4);
  r.Read("sim.faults.gnss_jump_for_s", &so.gnss.faults.jump_for_s, -1.0, 1e7);
  r.Read("sim.faults.gnss_delay_s", &so.gnss.faults.delay_s, 0.0, 60.0);
  std::vector<std::string> script;
  r.Read("sim.script", &script);
  for (const std::string& line : script) {
    std::istringstream in(line);
    ScriptSegment seg;
    std::string extra;
    if (!(in >> seg.duration_s >> seg.speed_mps >> seg.steering_rad) || (in >> extra) ||
        !(seg.duration_s > 0) || std::abs(seg.speed_mps) > 5 || std::abs(seg.steering_rad) > 1) {
      r.AddError(
          "sim.script",
          "segment \"" + line +
              "\" must be \"duration_s speed_mps steering_rad\" (duration > 0, |speed| <= 5, "
              "|steering| <= 1)");
      continue;
    }
    c.script.push_back(seg);
  }

  r.Read("lidar.port", &c.lidar.port);
  r.Read("lidar.baud", &c.lidar.baud, 50, 4'000'000);
  r.Read("link.port", &c.link.port);
  r.Read("link.baud", &c.link.baud, 50, 4'000'000);
  r.ReadChoice("gnss.source", &c.gnss.kind, {"serial", "tcp", "udp"});
  r.Read("gnss.port", &c.gnss.port);
  r.Read("gnss.baud", &c.gnss.baud, 50, 4'000'000);
  r.Read("gnss.host", &c.gnss.host);
  r.Read("gnss.net_port", &c.gnss.net_port, 1, 65535);

  c.safety.required = {"SCAN", "IMU", "MEGA_STATE"};
  r.Read("safety.required", &c.safety.required);
  r.Read("safety.stale_after_periods", &c.safety.stale_after_periods, 1.5, 100.0);
  r.Read("safety.operator_key_file", &c.operator_key_file);
  c.operator_key_file = resolve(c.operator_key_file);
  safety::SupervisorOptions& sv = c.supervisor;
  sv.inputs = c.safety;
  r.Read("safety.auto_arm", &sv.auto_arm);
  bool check_ekf = true;
  r.Read("safety.check_ekf", &check_ekf);
  if (!check_ekf) sv.ekf_unhealthy.action = safety::Action::kNone;
  r.Read("safety.max_speed_mps", &sv.max_speed_mps, 0.01, 10.0);
  r.Read("safety.creep_speed_mps", &sv.creep_speed_mps, 0.01, 10.0);
  r.Read("safety.battery_low_v", &sv.battery_low_v, 0.1, 100.0);
  r.Read("safety.battery_critical_v", &sv.battery_critical_v, 0.1, 100.0);
  r.Read("safety.gnss_min_sats", &sv.gnss_min_sats, 0, 64);
  r.Read("safety.gnss_max_hdop", &sv.gnss_max_hdop, 0.1, 100.0);
  if (const core::Status s = sv.Validate(); !s.ok()) r.AddError("safety", s.message());
  AUTOPILOT_RETURN_IF_ERROR(r.Finish());
  return c;
}

}  // namespace autopilot::app
