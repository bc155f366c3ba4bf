#pragma once
// The last stage before the vehicle: passes the controller's command through only while the
// safety supervisor allows driving and both inputs are fresh, valid and finite; otherwise it
// commands zero (motor off, steering centred) and says why. Once stopped (shutdown), zero for good.
// Units: speed m/s (base_link x), steering rad (positive left).
// Thread-safety: Decide() is a pure function.

#include <string>

#include "autopilot/core/channel.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::control {

struct DriveGateOptions {
  double command_timeout_s = 0.1;  // a control command older than this is stale, s, in (0, 1]
  double safety_timeout_s = 0.05;  // a safety verdict older than this is stale, s, in (0, 1]
  double max_speed_mps = 1.5;      // commands are clamped to +-this, m/s, in (0, 5]
  double max_steering_rad = 0.45;  // commands are clamped to +-this, rad, in (0, 1]
  core::Status Validate() const;
};

struct DriveInput {
  bool present = false;  // a message was ever received
  bool valid = false;    // its header's valid flag
  core::TimeUs publish_time_us = 0;
  // Control command, or the safety verdict (drive_allowed in `allowed`).
  bool allowed = false;
  float speed_mps = 0.0f;
  float steering_rad = 0.0f;
  float speed_limit_mps = -1.0f;  // safety verdict: the supervisor's limit; < 0 = none
  std::string reason;
};

struct DriveDecision {
  bool enabled = false;
  float speed_mps = 0.0f;
  float steering_rad = 0.0f;
  std::string reason;  // why it is zero; "" when enabled
};

DriveDecision Decide(const DriveGateOptions& options, const DriveInput& command,
                     const DriveInput& safety, core::TimeUs now_us, bool stopped);

}  // namespace autopilot::control
