#include "firmware/core/motor.h"

namespace autopilot {
namespace firmware {

namespace {

int32_t Max32(int32_t a, int32_t b) { return a > b ? a : b; }
int32_t Min32(int32_t a, int32_t b) { return a < b ? a : b; }

}  // namespace

const char* MotorOptions::Validate() const {
  if (max_speed_mmps < 100 || max_speed_mmps > 10000) return "max_speed_mmps must be in [100, 1e4]";
  if (accel_permille_per_tick < 1 || accel_permille_per_tick > 1000) {
    return "accel_permille_per_tick must be in [1, 1000]";
  }
  if (decel_permille_per_tick > 1000) return "decel_permille_per_tick must be in [0, 1000]";
  return nullptr;
}

int16_t MotorRamp::TargetDuty(int16_t speed_mmps) const {
  const uint16_t max_speed = options_.max_speed_mmps == 0 ? 1 : options_.max_speed_mmps;
  const int32_t duty = static_cast<int32_t>(speed_mmps) * 1000 / max_speed;
  return static_cast<int16_t>(Max32(-1000, Min32(1000, duty)));
}

MotorOutput MotorRamp::Stop() {
  duty_ = 0;
  return MotorOutput{};
}

MotorOutput MotorRamp::Update(bool armed, int16_t speed_mmps, bool brake) {
  if (!armed) return Stop();
  const int32_t target = TargetDuty(speed_mmps);
  int32_t duty = duty_;
  // Slowing down (or crossing zero): towards zero, at most to the target.
  if ((duty > 0 && target < duty) || (duty < 0 && target > duty)) {
    const int32_t stop_at = duty > 0 ? Max32(target, 0) : Min32(target, 0);
    const int32_t step = options_.decel_permille_per_tick;
    if (step == 0) {
      duty = stop_at;
    } else {
      duty = duty > 0 ? Max32(stop_at, duty - step) : Min32(stop_at, duty + step);
    }
  }
  // Speeding up from where that left us, in the target's direction.
  const int32_t accel = options_.accel_permille_per_tick;
  if (duty == 0 || (duty > 0 && target > duty) || (duty < 0 && target < duty)) {
    if (target > duty) duty = Min32(target, duty + accel);
    if (target < duty) duty = Max32(target, duty - accel);
  }
  duty_ = static_cast<int16_t>(duty);
  MotorOutput out;
  out.duty_permille = duty_;
  if (duty_ > 0) {
    out.mode = kMotorForward;
    out.enable_permille = static_cast<uint16_t>(duty_);
  } else if (duty_ < 0) {
    out.mode = kMotorReverse;
    out.enable_permille = static_cast<uint16_t>(-duty_);
  } else if (brake) {
    out.mode = kMotorBrake;
    out.enable_permille = 1000;
  }
  return out;
}

}  // namespace firmware
}  // namespace autopilot
