#pragma once
// The safety_supervisor row of the task table: the Supervisor core behind its channels. Each step
// gathers its inputs at this one boundary (every required channel's age against its nominal rate,
// the firmware's MEGA_STATE, the GNSS fix, the EKF's POSE_ESTIMATE, what the drive gate passes to
// the motor, the tasks the runner finds stopped, the operator's e-stops and signed commands) and
// publishes the verdict as SAFETY_STATUS. The e-stop is always honoured; every other command only
// when authenticated.
// Thread-safety: Step from one task; the channels are thread-safe.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "autopilot/core/channel.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/drive_command_t.hpp"
#include "autopilot/estop_t.hpp"
#include "autopilot/gnss_fix_t.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/operator_command_t.hpp"
#include "autopilot/pose_estimate_t.hpp"
#include "autopilot/safety/operator_commands.hpp"
#include "autopilot/safety/supervisor.hpp"
#include "autopilot/safety_status_t.hpp"

namespace autopilot::safety {

struct SupervisorNodeChannels {
  std::vector<const core::ChannelBase*> required;  // safety.required: fresh and valid, or a fault
  // Absent (nullptr) reads as never published: the supervisor's own checks say so.
  const core::LatestChannel<autopilot::mega_state_t>* mega_state = nullptr;
  const core::LatestChannel<autopilot::gnss_fix_t>* gnss_fix = nullptr;
  const core::LatestChannel<autopilot::pose_estimate_t>* pose = nullptr;
  const core::LatestChannel<autopilot::drive_command_t>* drive_command = nullptr;
  core::FifoChannel<autopilot::estop_t>* estops = nullptr;               // required
  core::FifoChannel<autopilot::operator_command_t>* commands = nullptr;  // required
  core::LatestChannel<autopilot::safety_status_t>* status = nullptr;     // the output
};

struct SupervisorNodeHooks {
  // The names of the tasks the runner finds stopped (hung in an activation, a periodic one
  // silent); empty = none.
  std::function<std::vector<std::string>()> stopped_tasks;
  // An accepted goal command's place or lat,lon; returns what SAFETY_STATUS reports of it.
  // Empty = this run has no navigation.
  std::function<std::string(const std::string& goal)> on_goal;
  // An accepted pose command's place or lat,lon (where the robot stands); as on_goal.
  std::function<std::string(const std::string& where)> on_pose;
  // An accepted cancel: the mission drops its goal and stops; returns the command's result.
  std::function<std::string()> on_cancel;
  // The wall-clock time (us since the epoch) a command's signature window is checked at, given
  // the command's own time; empty = the system clock now.
  std::function<std::int64_t(std::int64_t command_time_us)> wall_clock_us;
};

// `command` signed with `key` (its hmac filled in) as the OPERATOR_COMMAND message the
// supervisor authenticates: what `autopilot command`, the delivery page and the simulated
// operator send.
autopilot::operator_command_t SignedCommandMessage(const HmacKey& key, OperatorCommand command);

class SupervisorNode {
 public:
  // InvalidArgument when the options do not validate or a required channel is missing.
  // `authenticator` empty: no operator key, every command but the e-stop is rejected.
  static core::StatusOr<std::unique_ptr<SupervisorNode>> Create(
      const SupervisorOptions& options, std::optional<CommandAuthenticator> authenticator,
      SupervisorNodeChannels channels, SupervisorNodeHooks hooks = {});

  void Step(core::TaskContext& ctx);

 private:
  SupervisorNode(Supervisor supervisor, std::optional<CommandAuthenticator> authenticator,
                 SupervisorNodeChannels channels, SupervisorNodeHooks hooks);
  OperatorRequests TakeOperatorInput();

  Supervisor supervisor_;
  std::optional<CommandAuthenticator> authenticator_;
  SupervisorNodeChannels channels_;
  SupervisorNodeHooks hooks_;
  EstopLatch estop_;
  std::int64_t commands_accepted_ = 0;
  std::int64_t commands_rejected_ = 0;
  std::string last_command_result_;
};

}  // namespace autopilot::safety
