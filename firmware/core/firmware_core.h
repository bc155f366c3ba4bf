// The whole firmware logic without the hardware: host frames in, motor/servo set-points and
// link frames (Hello, Telemetry) out, from the sensor readings of each 200 Hz control tick.
// main.cpp is a thin shell around it (registers, ISRs, EEPROM); the host tests drive it directly.
// Units: time in microseconds of the firmware clock (uint32, wraps; differences only); see
// link::Telemetry for the telemetry fields' units.
// Thread-safety: one owner (the main loop).
// Edges: see SafetyMachine (arming, failsafe, latch), LinkReceiver (bad/stale frames),
// MotorRamp (stop at once when not armed), Calibration (invalid SetCalibration rejected and
// counted in rx_bad_frames; the last good one stays). Fixed buffers, no allocation.
#ifndef AUTOPILOT_FIRMWARE_CORE_FIRMWARE_CORE_H_
#define AUTOPILOT_FIRMWARE_CORE_FIRMWARE_CORE_H_

#include <stddef.h>
#include <stdint.h>

#include "firmware/core/dynamixel.h"
#include "firmware/core/link_receiver.h"
#include "firmware/core/motor.h"
#include "firmware/core/safety.h"
#include "firmware/core/sensors.h"
#include "firmware/core/steering.h"
#include "firmware/link_protocol.h"

namespace autopilot {
namespace firmware {

constexpr uint8_t kFirmwareMajor = 0;
constexpr uint8_t kFirmwareMinor = 1;
constexpr uint8_t kFirmwarePatch = 0;
constexpr uint8_t kAdcChannels = 7;              // board.h kAdcIrLeft..kAdcBoardTemp
constexpr uint8_t kMcusrWatchdogReset = 1 << 3;  // WDRF

// Worst loop time since the last telemetry frame and overruns since boot.
class LoopStats {
 public:
  void Record(uint32_t loop_time_us, uint16_t overruns);
  // The worst time since the last call, then starts a new window.
  uint16_t TakeMaxUs();
  uint16_t overruns() const { return overruns_; }

 private:
  uint16_t max_us_ = 0;
  uint16_t overruns_ = 0;
};

struct ImuReading {
  bool ok = false;  // the last TWI transactions succeeded (else kFaultImu, values held)
  bool mag_fresh = false;
  int16_t accel_raw[3] = {0, 0, 0};
  int16_t gyro_raw[3] = {0, 0, 0};
  int16_t mag_raw[3] = {0, 0, 0};  // in the accel axes
};

// One control tick's raw inputs.
struct SensorInputs {
  uint16_t adc[kAdcChannels] = {0, 0, 0, 0, 0, 0, 0};  // 10-bit counts by board.h channel
  bool bump_raw_pressed = false;                       // pin low
  ImuReading imu;
  bool servo_fault = false;
  ServoReadback servo;
};

struct Actuation {
  MotorOutput motor;
  uint16_t servo_goal_ticks = 2048;
};

struct FirmwareOptions {
  SafetyOptions safety;
  LinkReceiverOptions link;
  MotorOptions motor;
  BumpDebounceOptions bump;
  // The oldest a SensorInputs reading can be at its tick (the shell's ADC round robin: 7
  // channels of 104 us). A ClearLatch is judged at the first tick at least this long after its
  // frame, on readings taken after the request, [0, 5000].
  uint16_t sensor_age_max_us = 1000;
  const char* Validate() const;
};

class FirmwareCore {
 public:
  // `reset_cause`: MCUSR at boot; a watchdog reset raises kFaultWatchdogReset.
  FirmwareCore(const FirmwareOptions& options, const Calibration& calibration, uint8_t reset_cause);

  // Bytes from the host at `now_us`; handles every message they complete.
  void OnLinkBytes(const uint8_t* bytes, size_t n, uint32_t now_us);
  // The same with each byte's own receive time (the UART ISR's clock): a message counts from
  // its frame's last byte, however late the loop handles it (the failsafe timeout, seq resync).
  void OnLinkBytes(const uint8_t* bytes, const uint32_t* times_us, size_t n);
  // Between ticks: the failsafe timeout alone. True when the motor must stop now.
  bool CheckTimeout(uint32_t now_us);
  // One control tick. A ClearLatch received at least sensor_age_max_us before `now_us` is
  // applied here, after the latching conditions are evaluated on these inputs: it clears the
  // asked bits whose condition is gone at this tick (SafetyMachine::OnClearLatch).
  Actuation Control(uint32_t now_us, const SensorInputs& in);
  // Frames into `out` (link::kMaxFrame bytes); return their length.
  size_t BuildHello(uint8_t* out);
  size_t BuildTelemetry(uint32_t now_us, uint8_t* out);
  // The telemetry as it stands (what BuildTelemetry encodes), for tests.
  link::Telemetry MakeTelemetry(uint32_t now_us);

  // True once after an accepted SetCalibration: the shell stores it and re-runs servo setup.
  bool TakeCalibrationChanged();
  const Calibration& calibration() const { return calibration_; }
  uint8_t reset_cause() const { return reset_cause_; }
  LoopStats& loop_stats() { return loop_stats_; }
  const SafetyMachine& safety() const { return safety_; }
  const LinkReceiver& receiver() const { return receiver_; }
  uint8_t faults() const;

 private:
  void Handle(const HostMessage& m, uint32_t now_us);

  SafetyMachine safety_;
  LinkReceiver receiver_;
  MotorRamp motor_;
  BumpDebouncer bump_;
  Calibration calibration_;
  bool calibration_changed_ = false;
  uint16_t sensor_age_max_us_;
  uint8_t pending_clear_ = 0;  // ClearLatch bits not yet judged
  uint32_t pending_clear_us_ = 0;
  uint8_t reset_cause_;
  uint16_t tx_seq_ = 0;
  LoopStats loop_stats_;
  SensorInputs last_in_;
  bool bump_pressed_ = false;
  uint16_t ir_mm_[3] = {0, 0, 0};
  MotorOutput motor_out_;
};

}  // namespace firmware
}  // namespace autopilot

#endif  // AUTOPILOT_FIRMWARE_CORE_FIRMWARE_CORE_H_
