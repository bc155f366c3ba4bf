#pragma once
// The devices side of the task graph: the sensor channels, the driver shells and their byte
// sources (serial ports and network on the robot; the simulator's devices in `autopilot sim`),
// the simulator itself, and its scripted test command.
// Thread-safety: built at start-up; each step is called by its own task.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "autopilot/config/app_config.hpp"
#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/drive_command_t.hpp"
#include "autopilot/estop_t.hpp"
#include "autopilot/operator_command_t.hpp"
#include "autopilot/safety/operator_commands.hpp"
#include "autopilot/safety_status_t.hpp"

namespace autopilot::app {

class SensorGraph {
 public:
  // `simulate`: devices are the simulator's (seeded with `seed`; the Mega is `firmware_elf` in
  // simavr when given); else the robot's from config.
  static core::StatusOr<std::unique_ptr<SensorGraph>> Create(
      bool simulate, const config::AppConfig& config, std::uint64_t seed,
      const std::string& firmware_elf, const core::Clock& clock, core::ChannelRegistry* registry,
      core::LatestChannel<autopilot::drive_command_t>* drive,
      core::LatestChannel<autopilot::drive_command_t>* control,
      const core::LatestChannel<autopilot::safety_status_t>* safety);
  ~SensorGraph();

  // The step of a task of the table this graph runs, or an empty function.
  core::TaskStep StepFor(const std::string& task);
  // Start-up notes for the operator ("lidar /dev/ttyUSB0: not found, retrying every 1 s").
  const std::vector<std::string>& notes() const;
  // The robot's camera runs (a camera option is on and this is not the simulator).
  bool has_camera_driver() const;
  // The simulated operator of sim.events (its e-stop, then the release and a resume signed with
  // `key`), into the channels the supervisor reads. Simulation only; without a call, none.
  void SetSimOperator(core::FifoChannel<autopilot::estop_t>* estops,
                      core::FifoChannel<autopilot::operator_command_t>* commands,
                      std::optional<safety::HmacKey> key);

 private:
  struct Impl;
  explicit SensorGraph(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::app
