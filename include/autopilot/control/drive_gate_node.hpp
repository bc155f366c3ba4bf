#pragma once
// The drive_gate row of the task table: Decide() behind its channels. Each step reads the
// controller's request (CONTROL_COMMAND) and the supervisor's verdict (SAFETY_STATUS), either of
// which may be absent (no mission on the robot: zero), and publishes what the motor gets
// (DRIVE_COMMAND). Stop() makes every later step command zero: the first stage of an ordered stop.
// Thread-safety: Step and PublishZero from one task (or after the runner stopped); Stop from any
// thread.

#include <atomic>
#include <memory>
#include <string>

#include "autopilot/control/drive_gate.hpp"
#include "autopilot/core/channel.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/drive_command_t.hpp"
#include "autopilot/safety_status_t.hpp"

namespace autopilot::control {

struct DriveGateChannels {
  const core::LatestChannel<autopilot::drive_command_t>* control = nullptr;  // may be absent
  const core::LatestChannel<autopilot::safety_status_t>* safety = nullptr;   // may be absent
  core::LatestChannel<autopilot::drive_command_t>* drive = nullptr;          // the output
};

class DriveGateNode {
 public:
  // InvalidArgument when the options do not validate or the output channel is missing.
  static core::StatusOr<std::unique_ptr<DriveGateNode>> Create(const DriveGateOptions& options,
                                                               DriveGateChannels channels);

  void Step(core::TaskContext& ctx);
  // Sticky and idempotent: from the next step on, zero with the reason "stopped".
  void Stop() { stopped_.store(true); }
  bool stopped() const { return stopped_.load(); }
  // The last command after the tasks have stopped: zero.
  void PublishZero(core::TimeUs now_us, const std::string& reason);

 private:
  DriveGateNode(const DriveGateOptions& options, DriveGateChannels channels)
      : options_(options), channels_(channels) {}
  void Publish(const DriveDecision& d, core::TimeUs now_us);

  DriveGateOptions options_;
  DriveGateChannels channels_;
  std::atomic<bool> stopped_{false};
};

}  // namespace autopilot::control
