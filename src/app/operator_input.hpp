#pragma once
// The operator's way in: the e-stop (ESTOP, estop_t) and authenticated commands
// (OPERATOR_COMMAND, operator_command_t) received over LCM on their own thread, queued into FIFO
// channels the safety task drains. Nothing here judges a command: the supervisor does.
// Thread-safety: the receiving thread only publishes to the (thread-safe) channels.

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "autopilot/core/channel.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/estop_t.hpp"
#include "autopilot/operator_command_t.hpp"
#include "task_table.hpp"

namespace lcm {
class LCM;
}

namespace autopilot::app {

class OperatorInput {
 public:
  // Subscribes on `lcm_url`; fails when the provider cannot be opened.
  static core::StatusOr<std::unique_ptr<OperatorInput>> Start(
      const std::string& lcm_url, const core::Clock& clock,
      core::FifoChannel<autopilot::estop_t>* estops,
      core::FifoChannel<autopilot::operator_command_t>* commands);
  ~OperatorInput();  // stops and joins the thread

 private:
  OperatorInput() = default;
  std::unique_ptr<lcm::LCM> lcm_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace autopilot::app
