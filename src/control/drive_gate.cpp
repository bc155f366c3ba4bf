#include "autopilot/control/drive_gate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace autopilot::control {

core::Status DriveGateOptions::Validate() const {
  if (!(command_timeout_s > 0 && command_timeout_s <= 1))
    return core::InvalidArgumentError("command_timeout_s must be in (0, 1]");
  if (!(safety_timeout_s > 0 && safety_timeout_s <= 1))
    return core::InvalidArgumentError("safety_timeout_s must be in (0, 1]");
  if (!(max_speed_mps > 0 && max_speed_mps <= 5))
    return core::InvalidArgumentError("max_speed_mps must be in (0, 5]");
  if (!(max_steering_rad > 0 && max_steering_rad <= 1))
    return core::InvalidArgumentError("max_steering_rad must be in (0, 1]");
  return core::Status::Ok();
}

namespace {

// "" when the input is usable, else why not.
std::string Unusable(const char* what, const DriveInput& in, core::TimeUs now_us,
                     double timeout_s) {
  if (!in.present) return std::string(what) + " never received";
  if (!in.valid) return std::string(what) + " invalid";
  const double age_s = core::ToSeconds(now_us - in.publish_time_us);
  if (age_s > timeout_s) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "%s stale (%.2f s old)", what, age_s);
    return buf;
  }
  return "";
}

}  // namespace

DriveDecision Decide(const DriveGateOptions& options, const DriveInput& command,
                     const DriveInput& safety, core::TimeUs now_us, bool stopped) {
  DriveDecision d;
  if (stopped) {
    d.reason = "stopped";
    return d;
  }
  if (d.reason = Unusable("safety verdict", safety, now_us, options.safety_timeout_s);
      !d.reason.empty())
    return d;
  if (!safety.allowed) {
    d.reason =
        "safety: " + (safety.reason.empty() ? std::string("drive not allowed") : safety.reason);
    return d;
  }
  if (d.reason = Unusable("control command", command, now_us, options.command_timeout_s);
      !d.reason.empty())
    return d;
  if (!command.allowed) {
    d.reason = "controller: drive disabled";
    return d;
  }
  if (!std::isfinite(command.speed_mps) || !std::isfinite(command.steering_rad)) {
    d.reason = "control command not finite";
    return d;
  }
  auto max_speed = static_cast<float>(options.max_speed_mps);
  if (safety.speed_limit_mps >= 0.0f) max_speed = std::min(max_speed, safety.speed_limit_mps);
  const auto max_steer = static_cast<float>(options.max_steering_rad);
  d.enabled = true;
  d.speed_mps = std::clamp(command.speed_mps, -max_speed, max_speed);
  d.steering_rad = std::clamp(command.steering_rad, -max_steer, max_steer);
  return d;
}

}  // namespace autopilot::control
