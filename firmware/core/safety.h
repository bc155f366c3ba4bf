// The firmware's arming / failsafe / latched-stop state machine (link::FirmwareState).
// Units: time in microseconds of the firmware clock (uint32, wraps after 71 min; only
// differences are used), distances in mm, speeds in mm/s.
// Thread-safety: one owner (the control loop); no interrupts touch it.
// Edges: DISARMED at construction until a drive command carrying kDriveArm; ARMED follows each
// command; no valid drive command for failsafe_timeout_ms -> FAILSAFE (motor off, steering
// centred); bump, or an IR range nearer than ir_stop_mm while the commanded speed is forward ->
// STOP_LATCHED, which only ClearLatch leaves (to DISARMED) once every latched condition is gone.
// The last speed command is never kept past FAILSAFE/STOP_LATCHED: driving again needs a new
// armed command. Plain C++14, no allocation; builds with avr-gcc and the host compiler.
#ifndef AUTOPILOT_FIRMWARE_CORE_SAFETY_H_
#define AUTOPILOT_FIRMWARE_CORE_SAFETY_H_

#include <stdint.h>

#include "firmware/link_protocol.h"

namespace autopilot {
namespace firmware {

constexpr uint16_t kMinFailsafeTimeoutMs = 50;
constexpr uint16_t kMaxFailsafeTimeoutMs = 1000;
constexpr uint16_t kMinIrStopMm = 40;   // the SHARP curve's near end
constexpr uint16_t kMaxIrStopMm = 300;  // its far end
constexpr uint8_t kLatchingFaults =
    link::kFaultBump | link::kFaultIrLeft | link::kFaultIrCentre | link::kFaultIrRight;

struct SafetyOptions {
  uint16_t failsafe_timeout_ms = 200;  // no valid drive command this long -> FAILSAFE, [50, 1000]
  // The check trips this long before the timeout, so that the motor is off by the timeout
  // whatever the loop is doing when it falls (one control computation, ~1.6 ms), us, [0, 10000].
  uint16_t actuation_margin_us = 2000;
  uint16_t ir_stop_mm = 120;  // IR nearer than this while driving forward -> stop, [40, 300]
  // nullptr when valid, else the reason.
  const char* Validate() const;
};

class SafetyMachine {
 public:
  explicit SafetyMachine(const SafetyOptions& options);

  // A valid, fresh drive command (already framed, CRC- and seq-checked).
  void OnDriveCommand(const link::DriveCommand& command, uint16_t seq, uint32_t now_us);
  // Clears the asked fault bits whose condition is gone; STOP_LATCHED -> DISARMED once no
  // latching fault remains.
  void OnClearLatch(uint8_t faults);
  // Applies a SetConfig, clamping each value into its bounds (never rejects).
  void OnSetConfig(const link::SetConfig& config);
  // The failsafe timeout alone: cheap, may run between control ticks. True when it just tripped.
  bool CheckTimeout(uint32_t now_us);
  // One control tick: the timeout, then the latching conditions. `ir_mm` left/centre/right,
  // 0 = nothing in range.
  void Step(uint32_t now_us, bool bump_pressed, const uint16_t ir_mm[3]);
  // Sets fault bits that only ClearLatch removes (e.g. kFaultWatchdogReset at boot).
  void RaiseFault(uint8_t bits) { faults_ = static_cast<uint8_t>(faults_ | bits); }

  uint8_t state() const { return state_; }
  bool armed() const { return state_ == link::kArmed; }
  uint8_t faults() const { return faults_; }
  // Bump/IR conditions present at the last Step.
  uint8_t active_conditions() const { return active_; }
  // The command to follow; meaningful only while armed().
  const link::DriveCommand& command() const { return command_; }
  uint16_t last_command_seq() const { return last_command_seq_; }
  const SafetyOptions& options() const { return options_; }

 private:
  SafetyOptions options_;
  uint8_t state_ = link::kDisarmed;
  uint8_t faults_ = 0;
  uint8_t active_ = 0;
  link::DriveCommand command_{0, 0, 0};
  bool have_command_ = false;
  uint32_t last_command_us_ = 0;
  uint16_t last_command_seq_ = 0;
};

}  // namespace firmware
}  // namespace autopilot

#endif  // AUTOPILOT_FIRMWARE_CORE_SAFETY_H_
