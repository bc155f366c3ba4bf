// Drive motor command shaping for the L298: commanded speed -> signed PWM duty with an
// acceleration limit per control tick, and the coast/brake choice at zero.
// Units: speed in mm/s (base_link x), duty in permille (-1000..1000), limits in permille per
// control tick (200 Hz: 10 permille/tick = full duty in 0.5 s).
// Thread-safety: one owner (the control loop).
// Edges: not armed -> duty 0 and coast at once (no ramp down: a stop is never delayed); a sign
// change passes through zero; brake only when armed, at zero duty, and the command asks for it.
// Plain C++14, no allocation.
#ifndef AUTOPILOT_FIRMWARE_CORE_MOTOR_H_
#define AUTOPILOT_FIRMWARE_CORE_MOTOR_H_

#include <stdint.h>

namespace autopilot {
namespace firmware {

// The L298 input pattern (board.h): forward IN1 high; reverse IN2 high; brake both high with the
// enable driven fully on (the L298's fast stop); coast both low with the enable off.
enum MotorMode : uint8_t { kMotorCoast = 0, kMotorForward, kMotorReverse, kMotorBrake };

struct MotorOutput {
  MotorMode mode = kMotorCoast;
  uint16_t enable_permille = 0;  // OC4A duty, 0..1000
  int16_t duty_permille = 0;     // signed drive duty (0 when braking or coasting)
};

struct MotorOptions {
  uint16_t max_speed_mmps = 1500;         // speed at full duty, [100, 10000]
  uint16_t accel_permille_per_tick = 10;  // |duty| increase per tick, [1, 1000]
  uint16_t decel_permille_per_tick = 0;   // |duty| decrease per tick, 0 = at once, [0, 1000]
  const char* Validate() const;
};

class MotorRamp {
 public:
  explicit MotorRamp(const MotorOptions& options) : options_(options) {}

  // One control tick.
  MotorOutput Update(bool armed, int16_t speed_mmps, bool brake);
  // Immediate motor off (coast), e.g. when the failsafe trips between ticks.
  MotorOutput Stop();
  // The duty a speed asks for, clamped to +-1000.
  int16_t TargetDuty(int16_t speed_mmps) const;
  int16_t duty_permille() const { return duty_; }

 private:
  MotorOptions options_;
  int16_t duty_ = 0;
};

}  // namespace firmware
}  // namespace autopilot

#endif  // AUTOPILOT_FIRMWARE_CORE_MOTOR_H_
