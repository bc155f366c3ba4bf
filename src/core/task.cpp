#include "autopilot/core/task.hpp"

namespace autopilot::core {

Status TaskSpec::Validate() const {
  if (name.empty()) return InvalidArgumentError("task with an empty name");
  const std::string who = "task '" + name + "': ";
  if (period_us < 0) return InvalidArgumentError(who + "period_us < 0");
  if (periodic() == !trigger_channel.empty()) {
    return InvalidArgumentError(who + "needs exactly one of a period or a trigger channel");
  }
  if (budget_us <= 0) return InvalidArgumentError(who + "budget_us must be > 0");
  if (priority < 0 || priority > 99)
    return InvalidArgumentError(who + "priority must be in [0, 99]");
  if (cpu < -1) return InvalidArgumentError(who + "cpu must be -1 (any) or a CPU index");
  return Status::Ok();
}

}  // namespace autopilot::core
