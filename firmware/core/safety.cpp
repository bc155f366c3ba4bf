#include "firmware/core/safety.h"

namespace autopilot {
namespace firmware {

namespace {

uint16_t Clamp16(uint16_t v, uint16_t lo, uint16_t hi) { return v < lo ? lo : (v > hi ? hi : v); }

}  // namespace

const char* SafetyOptions::Validate() const {
  if (failsafe_timeout_ms < kMinFailsafeTimeoutMs || failsafe_timeout_ms > kMaxFailsafeTimeoutMs) {
    return "failsafe_timeout_ms must be in [50, 1000]";
  }
  if (actuation_margin_us > 10000) {
    return "actuation_margin_us must be in [0, 10000]";
  }
  if (ir_stop_mm < kMinIrStopMm || ir_stop_mm > kMaxIrStopMm) {
    return "ir_stop_mm must be in [40, 300]";
  }
  return nullptr;
}

SafetyMachine::SafetyMachine(const SafetyOptions& options) : options_(options) {
  options_.failsafe_timeout_ms =
      Clamp16(options_.failsafe_timeout_ms, kMinFailsafeTimeoutMs, kMaxFailsafeTimeoutMs);
  options_.ir_stop_mm = Clamp16(options_.ir_stop_mm, kMinIrStopMm, kMaxIrStopMm);
}

void SafetyMachine::OnDriveCommand(const link::DriveCommand& command, uint16_t seq,
                                   uint32_t now_us) {
  command_ = command;
  have_command_ = true;
  last_command_us_ = now_us;
  last_command_seq_ = seq;
  if (state_ == link::kStopLatched) return;  // only ClearLatch leaves a latched stop
  if (command.flags & link::kDriveArm) {
    state_ = link::kArmed;
    faults_ = static_cast<uint8_t>(faults_ & ~link::kFaultLinkTimeout);
  } else {
    state_ = link::kDisarmed;
  }
}

void SafetyMachine::OnClearLatch(uint8_t faults) {
  const uint8_t clearable = static_cast<uint8_t>(faults & ~active_);
  faults_ = static_cast<uint8_t>(faults_ & ~clearable);
  if (state_ == link::kStopLatched && (faults_ & kLatchingFaults) == 0) {
    state_ = link::kDisarmed;
    command_ = link::DriveCommand{0, 0, 0};
  }
}

void SafetyMachine::OnSetConfig(const link::SetConfig& config) {
  options_.failsafe_timeout_ms =
      Clamp16(config.failsafe_timeout_ms, kMinFailsafeTimeoutMs, kMaxFailsafeTimeoutMs);
  options_.ir_stop_mm = Clamp16(config.ir_stop_mm, kMinIrStopMm, kMaxIrStopMm);
}

bool SafetyMachine::CheckTimeout(uint32_t now_us) {
  if (state_ != link::kArmed) return false;
  const uint32_t timeout_us =
      static_cast<uint32_t>(options_.failsafe_timeout_ms) * 1000u - options_.actuation_margin_us;
  // Signed: a command stamped with a byte time later than `now_us` (read after the caller took
  // its clock) is fresh, not 71 minutes old.
  const int32_t age_us = static_cast<int32_t>(now_us - last_command_us_);
  if (have_command_ && age_us < static_cast<int32_t>(timeout_us)) return false;
  state_ = link::kFailsafe;
  faults_ = static_cast<uint8_t>(faults_ | link::kFaultLinkTimeout);
  // Forget the command: FAILSAFE must never resume on it.
  command_ = link::DriveCommand{0, 0, 0};
  return true;
}

void SafetyMachine::Step(uint32_t now_us, bool bump_pressed, const uint16_t ir_mm[3]) {
  CheckTimeout(now_us);
  uint8_t latch = bump_pressed ? static_cast<uint8_t>(link::kFaultBump) : 0;
  const uint8_t ir_bits[3] = {link::kFaultIrLeft, link::kFaultIrCentre, link::kFaultIrRight};
  // The three IR rangers look forward: only a forward command drives towards what they see.
  if (command_.speed_mmps > 0) {
    for (int i = 0; i < 3; ++i) {
      if (ir_mm[i] != 0 && ir_mm[i] < options_.ir_stop_mm) latch |= ir_bits[i];
    }
  }
  active_ = latch;
  if (latch != 0 && (state_ == link::kArmed || state_ == link::kStopLatched)) {
    state_ = link::kStopLatched;
    faults_ = static_cast<uint8_t>(faults_ | latch);
  }
}

}  // namespace firmware
}  // namespace autopilot
