// A behavioural model of one Dynamixel MX-28 smart servo on a Protocol 1.0 half-duplex bus, for
// the HIL harness: parses instruction packets, keeps the control table, answers status packets,
// and moves the present position towards the goal at the moving speed.
// Units: position in ticks (0..4095, 0.088 deg each), speed register in 0.114 rpm units, load in
// 0.1 % of max torque (bit 10 = CW), voltage in 0.1 V, temperature in deg C, time in us.
// Thread-safety: none; one model per simulated bus, used by one thread.
// Edges: bytes that do not form a valid packet are counted and skipped (the parser resyncs on the
// next 0xFF 0xFF); a bad checksum addressed to this servo answers a checksum error; broadcasts and
// other IDs never answer; out-of-range writes are refused with the range error bit.
#ifndef AUTOPILOT_TESTS_HIL_DYNAMIXEL_MODEL_H_
#define AUTOPILOT_TESTS_HIL_DYNAMIXEL_MODEL_H_

#include <array>
#include <cstdint>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::hil {

// Control table addresses (MX-28 e-manual, Protocol 1.0).
namespace mx28 {
constexpr std::uint8_t kModelNumber = 0;  // word, 29
constexpr std::uint8_t kFirmwareVersion = 2;
constexpr std::uint8_t kId = 3;
constexpr std::uint8_t kBaudRate = 4;
constexpr std::uint8_t kReturnDelayTime = 5;  // 2 us per unit
constexpr std::uint8_t kCwAngleLimit = 6;     // word
constexpr std::uint8_t kCcwAngleLimit = 8;    // word
constexpr std::uint8_t kTemperatureLimit = 11;
constexpr std::uint8_t kMinVoltageLimit = 12;
constexpr std::uint8_t kMaxVoltageLimit = 13;
constexpr std::uint8_t kMaxTorque = 14;  // word
constexpr std::uint8_t kStatusReturnLevel = 16;
constexpr std::uint8_t kAlarmLed = 17;
constexpr std::uint8_t kShutdown = 18;
constexpr std::uint8_t kTorqueEnable = 24;
constexpr std::uint8_t kLed = 25;
constexpr std::uint8_t kGoalPosition = 30;  // word
constexpr std::uint8_t kMovingSpeed = 32;   // word
constexpr std::uint8_t kTorqueLimit = 34;   // word
constexpr std::uint8_t kPresentPosition = 36;
constexpr std::uint8_t kPresentSpeed = 38;
constexpr std::uint8_t kPresentLoad = 40;
constexpr std::uint8_t kPresentVoltage = 42;
constexpr std::uint8_t kPresentTemperature = 43;
constexpr std::uint8_t kRegistered = 44;
constexpr std::uint8_t kMoving = 46;
constexpr std::uint8_t kLock = 47;
constexpr std::uint8_t kPunch = 48;  // word
constexpr std::uint8_t kGoalAcceleration = 73;
constexpr std::size_t kTableSize = 74;

constexpr std::uint8_t kBroadcastId = 0xFE;

enum Instruction : std::uint8_t {
  kPing = 0x01,
  kRead = 0x02,
  kWrite = 0x03,
  kRegWrite = 0x04,
  kAction = 0x05,
  kFactoryReset = 0x06,
  kSyncWrite = 0x83,
  kBulkRead = 0x92,
};

enum ErrorBit : std::uint8_t {
  kErrorVoltage = 1 << 0,
  kErrorAngleLimit = 1 << 1,
  kErrorOverheating = 1 << 2,
  kErrorRange = 1 << 3,
  kErrorChecksum = 1 << 4,
  kErrorOverload = 1 << 5,
  kErrorInstruction = 1 << 6,
};
}  // namespace mx28

struct Mx28Options {
  std::uint8_t id = 1;          // factory default 1; 0..252
  double max_speed_rpm = 55.0;  // no-load speed at 12 V; used for moving speed 0 ("max")
  std::uint16_t initial_position_ticks = 2048;  // where the horn is at power-up, 0..4095
  std::uint8_t voltage_dv = 120;                // present voltage, 0.1 V
  std::uint8_t temperature_c = 40;              // present temperature
  core::Status Validate() const;
};

struct Mx28Counters {
  std::int64_t bytes = 0;
  std::int64_t packets = 0;         // well-formed packets for any ID
  std::int64_t packets_for_me = 0;  // addressed to this ID or broadcast
  std::int64_t checksum_errors = 0;
  std::int64_t malformed = 0;       // bad length or parameters for the instruction
  std::int64_t status_packets = 0;  // answers sent
  std::int64_t reads = 0;
  std::int64_t writes = 0;
};

// One goal-position write as the servo saw it.
struct GoalWrite {
  core::TimeUs time_us = 0;
  std::uint16_t goal_ticks = 0;
};

class Mx28Model {
 public:
  explicit Mx28Model(const Mx28Options& options = {});

  // One byte the controller drove on the bus at `now_us`. When it completes an instruction that
  // asks for an answer, the status packet is appended to `reply`.
  void Receive(std::uint8_t byte, core::TimeUs now_us, std::vector<std::uint8_t>* reply);
  // Moves the present position towards the goal up to `now_us` (time only moves forward).
  void Advance(core::TimeUs now_us);
  // Power cycle: the control table returns to its defaults, position stays where it is.
  void PowerCycle();

  // Delay between the end of an instruction and the first status byte (register 5, 2 us/unit).
  core::DurationUs return_delay_us() const { return 2 * table_[mx28::kReturnDelayTime]; }

  // Test controls: the outside world acting on the servo.
  void SetLoad(int load);  // -1023..1023, negative = CW
  void SetTemperatureC(std::uint8_t c) { table_[mx28::kPresentTemperature] = c; }
  void SetVoltageDv(std::uint8_t dv) { table_[mx28::kPresentVoltage] = dv; }
  void SetOverload(bool on) { overload_ = on; }

  std::uint8_t ReadByte(std::uint8_t addr) const;
  std::uint16_t ReadWord(std::uint8_t addr) const;
  bool torque_enabled() const { return table_[mx28::kTorqueEnable] != 0; }
  std::uint16_t goal_position_ticks() const { return ReadWord(mx28::kGoalPosition); }
  std::uint16_t present_position_ticks() const { return ReadWord(mx28::kPresentPosition); }
  // The current hardware error bits (voltage, overheating, overload).
  std::uint8_t HardwareErrors() const;
  const Mx28Counters& counters() const { return counters_; }
  const std::vector<GoalWrite>& goal_writes() const { return goal_writes_; }

 private:
  void Execute(core::TimeUs now_us, std::vector<std::uint8_t>* reply);
  // Applies `n` bytes at `addr`; returns the error bits of the attempt.
  std::uint8_t ApplyWrite(std::uint8_t addr, const std::uint8_t* data, std::size_t n,
                          core::TimeUs now_us);
  void Answer(std::uint8_t error, const std::uint8_t* params, std::size_t n, bool is_read,
              bool is_ping, std::vector<std::uint8_t>* reply);
  void WriteWord(std::uint8_t addr, std::uint16_t v);
  void Defaults();

  enum class ParseState { kHeader1, kHeader2, kId, kLength, kBody };

  Mx28Options options_;
  std::array<std::uint8_t, mx28::kTableSize> table_{};
  double position_ticks_ = 0;  // continuous present position
  core::TimeUs last_advance_us_ = -1;
  bool overload_ = false;
  std::vector<std::uint8_t> registered_;  // REG_WRITE: address then data
  std::vector<GoalWrite> goal_writes_;

  ParseState state_ = ParseState::kHeader1;
  std::uint8_t id_ = 0;
  std::uint8_t length_ = 0;
  std::array<std::uint8_t, 256> body_{};  // instruction, parameters, checksum
  std::size_t body_size_ = 0;
  Mx28Counters counters_;
};

}  // namespace autopilot::hil

#endif  // AUTOPILOT_TESTS_HIL_DYNAMIXEL_MODEL_H_
