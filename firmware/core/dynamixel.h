// Dynamixel Protocol 1.0 for the MX-28 steering servo: instruction packet building, an
// incremental packet parser (status packets; instruction packets parse the same way, for servo
// models), and ServoBus, the per-cycle transaction sequencer (setup writes, goal position write,
// present position/load/temperature read, each with a response timeout).
// Wire: 0xFF 0xFF id length(params + 2) instruction|error params... checksum, where
// checksum = ~(id + length + instruction + params) & 0xFF.
// Units: positions in ticks (0..4095), time in microseconds of the firmware clock (wraps).
// Thread-safety: one owner (the main loop); the UART ISR only moves bytes.
// Edges: a bad checksum, an over-long length, or a packet from another id is counted and
// dropped, and the parser resynchronises on the next 0xFF 0xFF; a missing answer times out and
// is counted; three failed transactions in a row, or a status with error bits, raise the fault.
// Plain C++14, fixed buffers.
#ifndef AUTOPILOT_FIRMWARE_CORE_DYNAMIXEL_H_
#define AUTOPILOT_FIRMWARE_CORE_DYNAMIXEL_H_

#include <stddef.h>
#include <stdint.h>

#include "firmware/core/steering.h"

namespace autopilot {
namespace firmware {
namespace dxl {

constexpr uint8_t kPing = 0x01;
constexpr uint8_t kReadData = 0x02;
constexpr uint8_t kWriteData = 0x03;
constexpr uint8_t kBroadcastId = 0xFE;

// MX-28 control table (Protocol 1.0).
constexpr uint8_t kAddrCwAngleLimit = 6;   // u16
constexpr uint8_t kAddrCcwAngleLimit = 8;  // u16
constexpr uint8_t kAddrTorqueEnable = 24;  // u8
constexpr uint8_t kAddrGoalPosition = 30;  // u16
constexpr uint8_t kAddrMovingSpeed = 32;   // u16
constexpr uint8_t kAddrPresentPosition = 36;
constexpr uint8_t kAddrPresentLoad = 40;
constexpr uint8_t kAddrPresentTemperature = 43;
// One read covers position (36), speed (38), load (40), voltage (42), temperature (43).
constexpr uint8_t kStateReadLength = kAddrPresentTemperature - kAddrPresentPosition + 1;

// Status error bits.
constexpr uint8_t kErrorVoltage = 1 << 0;
constexpr uint8_t kErrorAngleLimit = 1 << 1;
constexpr uint8_t kErrorOverheating = 1 << 2;
constexpr uint8_t kErrorRange = 1 << 3;
constexpr uint8_t kErrorChecksum = 1 << 4;
constexpr uint8_t kErrorOverload = 1 << 5;
constexpr uint8_t kErrorInstruction = 1 << 6;

constexpr uint8_t kMaxParams = 16;
constexpr size_t kMaxPacket = 6 + kMaxParams;

// Checksum over id, length, instruction/error and params (everything after 0xFF 0xFF).
uint8_t Checksum(const uint8_t* from_id, size_t n);
// A whole instruction packet into `out` (`cap` bytes); returns its length, 0 if it does not fit.
size_t BuildInstruction(uint8_t id, uint8_t instruction, const uint8_t* params, uint8_t n_params,
                        uint8_t* out, size_t cap);
size_t BuildPing(uint8_t id, uint8_t* out, size_t cap);
size_t BuildRead(uint8_t id, uint8_t address, uint8_t length, uint8_t* out, size_t cap);
size_t BuildWrite8(uint8_t id, uint8_t address, uint8_t value, uint8_t* out, size_t cap);
size_t BuildWrite16(uint8_t id, uint8_t address, uint16_t value, uint8_t* out, size_t cap);
// A status packet (what a servo answers), for tests and servo models.
size_t BuildStatus(uint8_t id, uint8_t error, const uint8_t* params, uint8_t n_params, uint8_t* out,
                   size_t cap);

struct Packet {
  uint8_t id = 0;
  uint8_t code = 0;  // the instruction, or the status's error bits
  uint8_t n_params = 0;
  uint8_t params[kMaxParams] = {};
};

struct ParserCounters {
  uint16_t packets = 0;
  uint16_t bad_checksum = 0;
  uint16_t bad_length = 0;
};

class PacketParser {
 public:
  // True when `byte` completed a packet with a good checksum; packet() holds it.
  bool Feed(uint8_t byte);
  void Reset() { state_ = kHeader1; }
  const Packet& packet() const { return packet_; }
  const ParserCounters& counters() const { return counters_; }

 private:
  enum State : uint8_t { kHeader1, kHeader2, kId, kLength, kCode, kParams, kChecksum };
  State state_ = kHeader1;
  uint8_t length_ = 0;
  uint8_t sum_ = 0;
  Packet packet_;
  ParserCounters counters_;
};

// MX-28 present load (address 40): bits 0-9 magnitude, bit 10 set = clockwise; CW negative.
int16_t LoadFromRaw(uint16_t raw);

}  // namespace dxl

struct ServoBusOptions {
  uint8_t id = 1;                       // board::kDynamixelId, [0, 253]
  uint16_t response_timeout_us = 1500;  // per transaction after its packet, [200, 2400];
                                        // covers the MX-28's default 500 us return delay
  uint16_t moving_speed = 0;            // address 32: 0 = the servo's maximum, [0, 1023]
  uint8_t fault_after_failures = 3;     // consecutive failed transactions -> fault, [1, 100]
  uint16_t setup_retry_cycles = 200;    // cycles between setup attempts while unanswered, [1, 2000]
  const char* Validate() const;
};

struct ServoReadback {
  uint16_t position_ticks = 0;
  int16_t load = 0;
  uint8_t temperature_c = 0;
  uint8_t error = 0;  // the last status's error bits
};

struct ServoBusCounters {
  uint16_t transactions = 0;
  uint16_t timeouts = 0;
  uint16_t bad_replies = 0;  // wrong id or parameter count
  uint16_t busy_cycles = 0;  // StartCycle while the last cycle was still running
};

class ServoBus {
 public:
  explicit ServoBus(const ServoBusOptions& options) : options_(options) {}

  // Angle limits from `calibration`, moving speed, torque enable: sent before the next cycle's
  // goal write, and again every setup_retry_cycles until all three are answered.
  void RequestSetup(const Calibration& calibration);
  // Queues this cycle's goal write and state read. False (counted) when still busy.
  bool StartCycle(uint16_t goal_ticks, uint32_t now_us);
  // The packet to transmit now (0 when none); the response timeout runs from here.
  size_t TakeTx(uint8_t* out, size_t cap, uint32_t now_us);
  // A byte received from the bus (the driver does not echo its own transmission).
  void OnRxByte(uint8_t byte);
  // Times out an unanswered transaction.
  void Poll(uint32_t now_us);

  bool busy() const { return step_ < n_steps_; }
  bool fault() const;
  bool setup_done() const { return !setup_pending_; }
  const ServoReadback& readback() const { return readback_; }
  const ServoBusCounters& counters() const { return counters_; }
  const dxl::ParserCounters& parser_counters() const { return parser_.counters(); }

 private:
  enum Step : uint8_t { kLimits, kSpeed, kTorque, kGoal, kRead };
  void Finish(bool ok);

  ServoBusOptions options_;
  dxl::PacketParser parser_;
  Calibration calibration_;
  bool setup_pending_ = false;
  bool setup_failed_ = false;
  uint16_t cycles_since_setup_ = 0;
  Step steps_[5] = {};
  uint8_t n_steps_ = 0;
  uint8_t step_ = 0;
  bool waiting_ = false;
  uint32_t sent_us_ = 0;
  uint16_t goal_ticks_ = 0;
  uint8_t failures_ = 0;
  ServoReadback readback_;
  ServoBusCounters counters_;
};

}  // namespace firmware
}  // namespace autopilot

#endif  // AUTOPILOT_FIRMWARE_CORE_DYNAMIXEL_H_
