#include "task_table.hpp"

namespace autopilot::app {

using core::PeriodFromRateUs;

const std::vector<core::TaskSpec>& TaskTable() {
  // Later capabilities add their rows here: drivers, estimation, mapping, planning, control,
  // safety (see ARCHITECTURE.md). Priorities are SCHED_FIFO on the robot, higher runs first.
  static const std::vector<core::TaskSpec> table = {
      //  name            period_us               trigger  budget_us  priority  cpu
      {kDriveGateTask, PeriodFromRateUs(50.0), "", 1'000, 80, -1},
      {kTelemetryTask, PeriodFromRateUs(10.0), "", 20'000, 10, -1},
  };
  return table;
}

const core::TaskSpec& ReplayTask() {
  static const core::TaskSpec row = {kReplayTask, PeriodFromRateUs(1000.0), "", 1'000, 0, -1};
  return row;
}

const std::vector<core::ChannelSpec>& ChannelTable() {
  static const std::vector<core::ChannelSpec> table = {
      //  name            type                          rate_hz  logged
      {kRunInfo, "autopilot.run_info_t", 0.0, true},
      {kControlCommand, "autopilot.drive_command_t", 50.0, true},
      {kSafetyStatus, "autopilot.safety_status_t", 100.0, true},
      {kDriveCommand, "autopilot.drive_command_t", 50.0, true},
  };
  return table;
}

}  // namespace autopilot::app
