// `autopilot doctor [--config F] [--at PLACE]`: the pre-flight check on the robot (doctor.hpp).

#include <cstdio>
#include <memory>
#include <string>

#include "commands.hpp"
#include "data_paths.hpp"
#include "doctor.hpp"

namespace autopilot::app {

void AddDoctorCommand(const CommandContext& ctx) {
  auto options = std::make_shared<DoctorOptions>();
  options->config_path = DataPath("config/robot.toml");
  CLI::App* doctor = ctx.app->add_subcommand(
      "doctor",
      "Pre-flight check on the robot (stop the service first): config, lidar, Mega, GNSS, "
      "camera, calibration, map and start, key files, real-time, clock; one line each, ok / "
      "warn / FAIL with what to do; exit 0, 1 (a warning) or 2 (a failure)");
  doctor->add_option("--config", options->config_path, "The robot's config")
      ->capture_default_str();
  doctor->add_option("--at", options->start,
                     "Where the robot will start (a place or \"lat,lon\"): checked to lie on the "
                     "map's routable graph; default sim.start_place");
  doctor->add_option("--timeout", options->device_timeout_s, "Seconds to wait for each device")
      ->check(CLI::Range(0.1, 60.0))
      ->capture_default_str();
  OnRun(doctor, ctx, [options] {
    const std::vector<DoctorLine> lines = RunDoctor(*options);
    for (const DoctorLine& l : lines) std::printf("%s\n", FormatDoctorLine(l).c_str());
    return DoctorExitCode(lines);
  });
}

}  // namespace autopilot::app
