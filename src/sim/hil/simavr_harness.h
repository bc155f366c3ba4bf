// Hardware-in-the-loop harness: runs an ATmega2560 firmware ELF in libsimavr at 16 MHz and wires
// it to the robot's board (firmware/board.h): UART0 <-> the host link, UART2 + PG5 <-> an MX-28
// model, TWI <-> the MPU9250/AK8963 models, ADC <-> IR/battery/current/temperature voltages, PD2
// <-> the bump switch, and PA0/PA1 + OC4A read back as the motor's direction and duty.
// Time: simulated time is the AVR cycle count (now_us = cycles / 16); nothing waits on a wall
// clock. RunUntil() advances it; all timestamps (captured bytes, motor trace) are in it.
// Thread-safety: none; one harness per thread (simavr keeps no shared state between instances).
// Edges: a firmware that crashes, or sleeps with interrupts off, halts the core: RunUntil() then
// returns an error and time stops; host bytes sent while the UART receiver is off are lost, as
// on the wire; captured output is bounded (oldest kept, excess counted).
#ifndef AUTOPILOT_TESTS_HIL_SIMAVR_HARNESS_H_
#define AUTOPILOT_TESTS_HIL_SIMAVR_HARNESS_H_

#include <cstdint>
#include <deque>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "dynamixel_model.h"
#include "mpu9250_model.h"

struct avr_t;
struct avr_irq_t;

namespace autopilot::hil {

struct HarnessOptions {
  std::string firmware_elf;            // path of the ATmega2560 ELF (no .mmcu section needed)
  std::uint32_t cpu_hz = 16000000;     // the Mega's crystal
  std::uint32_t link_baud = 500000;    // host -> firmware pacing of UART0, 8N1
  std::uint32_t servo_baud = 1000000;  // MX-28 -> firmware pacing of UART2, 8N1
  // Resolution of the motor trace (how often PA0/PA1/OC4A are sampled), (0, 10000] us.
  core::DurationUs motor_sample_period_us = 50;
  std::size_t max_captured_bytes = 1 << 22;  // firmware -> host bytes kept between Take calls
  Mx28Options servo;
  Ak8963Options magnetometer;
  core::Status Validate() const;
};

// One byte the firmware wrote to UDR0, with the simulated time of the write.
struct TimedByte {
  core::TimeUs time_us = 0;
  std::uint8_t byte = 0;
};

// The L298's inputs as the firmware drives them.
struct MotorOutput {
  bool in1 = false;          // PA0
  bool in2 = false;          // PA1
  double duty = 0.0;         // OC4A duty, 0..1 (OCR4A / TOP of the configured PWM mode)
  bool pwm_enabled = false;  // Timer4 running with OC4A connected in a PWM mode
  // Forward duty > 0, reverse < 0, brake or coast 0; in permille like Telemetry.
  int signed_duty_permille() const;
  bool braking() const { return in1 && in2; }
  bool operator==(const MotorOutput&) const = default;
};

struct MotorSample {
  core::TimeUs time_us = 0;  // first sample showing this output
  MotorOutput output;
};

struct HarnessCounters {
  std::int64_t host_bytes_sent = 0;         // delivered into UART0's receiver
  std::int64_t host_bytes_dropped = 0;      // lost: receiver off, or XOFF
  std::int64_t firmware_bytes = 0;          // captured from UART0
  std::int64_t firmware_bytes_dropped = 0;  // beyond max_captured_bytes
  std::int64_t servo_bytes_heard = 0;       // UART2 bytes while PG5 was high (transmit)
  std::int64_t servo_bytes_unheard = 0;     // UART2 bytes written while PG5 was low
  std::int64_t servo_reply_bytes = 0;       // delivered to UART2 (PG5 low)
  std::int64_t servo_reply_bytes_lost = 0;  // the firmware still had PG5 high
  std::int64_t twi_unknown_address = 0;
  std::int64_t twi_status_fixes = 0;  // libsimavr 1.6's SLA+W status corrected
  std::int64_t twi_twint_clears = 0;  // libsimavr 1.6's TWINT cleared on a write of one
  std::int64_t resets = 0;            // external resets by the harness
};

class SimavrHarness {
 public:
  static core::StatusOr<std::unique_ptr<SimavrHarness>> Create(const HarnessOptions& options);
  ~SimavrHarness();
  SimavrHarness(const SimavrHarness&) = delete;
  SimavrHarness& operator=(const SimavrHarness&) = delete;

  core::TimeUs now_us() const;
  // Runs the firmware until simulated time reaches `until_us` (no-op if already there).
  core::Status RunUntil(core::TimeUs until_us);
  core::Status RunFor(core::DurationUs duration_us) { return RunUntil(now_us() + duration_us); }
  // Pulls RESET: the core restarts from its reset vector, time keeps going, inputs stay applied.
  void Reset();
  bool halted() const { return halted_; }

  // Host link. Bytes are queued and clocked into UART0 at link_baud.
  void SendToFirmware(std::span<const std::uint8_t> bytes);
  std::size_t host_bytes_pending() const { return host_tx_.size(); }
  // Everything the firmware sent since the last call, oldest first.
  std::vector<TimedByte> TakeFromFirmware();

  // Board inputs.
  void SetAdcMillivolts(int channel, std::uint32_t millivolts);  // channel 0..15, 0..5000 mV
  // SHARP GP2Y0A41SK0F output for an object at `range_m` (data-sheet fit d_cm = 12.08 V^-1.058,
  // 4..30 cm; beyond, the curve continues; < 0 = nothing: 0.3 V, a far reading).
  void SetIrRangeM(int sensor, double range_m);  // sensor 0 left, 1 centre, 2 right
  void SetBatteryMainV(double volts);            // 6S, 1:6 divider
  void SetBatteryAuxV(double volts);             // 3S, 1:3 divider
  void SetCurrentA(double amps);                 // ACS712-20A: 2.5 V + 0.1 V/A
  void SetBoardTempC(double celsius);            // TMP36: 0.5 V + 10 mV/C
  void SetBumpPressed(bool pressed);             // PD2, active low

  // Outputs.
  MotorOutput motor() const;
  // Every change of the motor output since the start (first entry: the state at start).
  const std::vector<MotorSample>& motor_trace() const { return motor_trace_; }
  Mx28Model& servo() { return servo_; }
  Mpu9250Model& imu() { return mpu_; }
  Ak8963Model& magnetometer() { return ak_; }
  const HarnessCounters& counters() const { return counters_; }
  avr_t* avr() { return avr_; }  // for probes the harness does not offer

  // The SHARP curve used by SetIrRangeM, exposed for tests.
  static double IrVoltage(double range_m);

 private:
  explicit SimavrHarness(const HarnessOptions& options);
  core::Status Load();
  void ConfigurePeripherals();  // after every reset: UART flags, reset cause, input levels
  void ApplyInputs();
  void SampleMotor();
  void ArmEventTimer();
  std::uint64_t ServiceEvents();  // returns the next event's cycle, 0 if none
  std::uint64_t UsToCycles(core::TimeUs us) const;

  static void OnLinkByte(avr_irq_t* irq, std::uint32_t value, void* param);
  static void OnLinkXon(avr_irq_t* irq, std::uint32_t value, void* param);
  static void OnLinkXoff(avr_irq_t* irq, std::uint32_t value, void* param);
  static void OnServoByte(avr_irq_t* irq, std::uint32_t value, void* param);
  static void OnTwi(avr_irq_t* irq, std::uint32_t value, void* param);
  static void OnTwiStatus(avr_irq_t* irq, std::uint32_t value, void* param);
  static void OnTwcrWrite(avr_t* avr, std::uint16_t addr, std::uint8_t value, void* param);
  static std::uint64_t OnEventTimer(avr_t* avr, std::uint64_t when, void* param);

  struct TimedReply {
    std::uint64_t cycle = 0;
    std::uint8_t byte = 0;
  };

  HarnessOptions options_;
  avr_t* avr_ = nullptr;
  bool halted_ = false;
  bool terminated_ = false;  // simavr already freed the core (sleep with interrupts off)

  std::deque<std::uint8_t> host_tx_;
  std::uint64_t next_host_byte_cycle_ = 0;
  bool link_xoff_ = false;
  std::vector<TimedByte> captured_;

  Mx28Model servo_;
  std::deque<TimedReply> servo_tx_;
  std::vector<std::uint8_t> servo_reply_scratch_;

  Mpu9250Model mpu_;
  Ak8963Model ak_;
  TwiDevice* twi_peer_ = nullptr;
  std::uint8_t twi_peer_address_ = 0;
  bool twi_sla_w_pending_ = false;

  std::uint32_t adc_mv_[16] = {};
  bool bump_pressed_ = false;

  std::vector<MotorSample> motor_trace_;
  std::uint64_t next_motor_sample_cycle_ = 0;
  HarnessCounters counters_;
};

}  // namespace autopilot::hil

#endif  // AUTOPILOT_TESTS_HIL_SIMAVR_HARNESS_H_
