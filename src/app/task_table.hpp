#pragma once
// The robot in two tables: every task (rate or trigger, budget, priority, CPU) and every
// channel (type, nominal rate, logged). Reading these is reading the robot.

#include <vector>

#include "autopilot/core/channel.hpp"
#include "autopilot/core/task.hpp"

namespace autopilot::app {

inline constexpr const char* kControlCommand = "CONTROL_COMMAND";
inline constexpr const char* kSafetyStatus = "SAFETY_STATUS";
inline constexpr const char* kDriveCommand = "DRIVE_COMMAND";
inline constexpr const char* kRunInfo = "RUN_INFO";

// Task names, as the table and the config's [tasks.*] use them.
inline constexpr const char* kDriveGateTask = "drive_gate";
inline constexpr const char* kTelemetryTask = "telemetry";
inline constexpr const char* kReplayTask = "replay_source";

const std::vector<core::TaskSpec>& TaskTable();
// The extra row of `autopilot replay`: plays the log in 1 ms steps of the virtual clock.
const core::TaskSpec& ReplayTask();
// Channels the app registers (RUNTIME_STATS is the telemetry task's own).
const std::vector<core::ChannelSpec>& ChannelTable();

}  // namespace autopilot::app
