#include "firmware/core/dynamixel.h"

namespace autopilot {
namespace firmware {
namespace dxl {

uint8_t Checksum(const uint8_t* from_id, size_t n) {
  uint8_t sum = 0;
  for (size_t i = 0; i < n; ++i) sum = static_cast<uint8_t>(sum + from_id[i]);
  return static_cast<uint8_t>(~sum);
}

size_t BuildInstruction(uint8_t id, uint8_t instruction, const uint8_t* params, uint8_t n_params,
                        uint8_t* out, size_t cap) {
  const size_t n = static_cast<size_t>(n_params) + 6;
  if (n_params > kMaxParams || n > cap) return 0;
  out[0] = 0xFF;
  out[1] = 0xFF;
  out[2] = id;
  out[3] = static_cast<uint8_t>(n_params + 2);
  out[4] = instruction;
  for (uint8_t i = 0; i < n_params; ++i) out[5 + i] = params[i];
  out[n - 1] = Checksum(out + 2, n - 3);
  return n;
}

size_t BuildStatus(uint8_t id, uint8_t error, const uint8_t* params, uint8_t n_params, uint8_t* out,
                   size_t cap) {
  return BuildInstruction(id, error, params, n_params, out, cap);
}

size_t BuildPing(uint8_t id, uint8_t* out, size_t cap) {
  return BuildInstruction(id, kPing, nullptr, 0, out, cap);
}

size_t BuildRead(uint8_t id, uint8_t address, uint8_t length, uint8_t* out, size_t cap) {
  const uint8_t p[2] = {address, length};
  return BuildInstruction(id, kReadData, p, 2, out, cap);
}

size_t BuildWrite8(uint8_t id, uint8_t address, uint8_t value, uint8_t* out, size_t cap) {
  const uint8_t p[2] = {address, value};
  return BuildInstruction(id, kWriteData, p, 2, out, cap);
}

size_t BuildWrite16(uint8_t id, uint8_t address, uint16_t value, uint8_t* out, size_t cap) {
  const uint8_t p[3] = {address, static_cast<uint8_t>(value & 0xff),
                        static_cast<uint8_t>(value >> 8)};
  return BuildInstruction(id, kWriteData, p, 3, out, cap);
}

bool PacketParser::Feed(uint8_t byte) {
  switch (state_) {
    case kHeader1:
      if (byte == 0xFF) state_ = kHeader2;
      return false;
    case kHeader2:
      state_ = byte == 0xFF ? kId : kHeader1;
      return false;
    case kId:
      if (byte == 0xFF) return false;  // a third 0xFF: still in the preamble
      packet_.id = byte;
      sum_ = byte;
      state_ = kLength;
      return false;
    case kLength:
      if (byte < 2 || byte > kMaxParams + 2) {
        if (counters_.bad_length != 0xffff) ++counters_.bad_length;
        state_ = byte == 0xFF ? kHeader2 : kHeader1;
        return false;
      }
      length_ = byte;
      sum_ = static_cast<uint8_t>(sum_ + byte);
      state_ = kCode;
      return false;
    case kCode:
      packet_.code = byte;
      packet_.n_params = 0;
      sum_ = static_cast<uint8_t>(sum_ + byte);
      state_ = length_ > 2 ? kParams : kChecksum;
      return false;
    case kParams:
      packet_.params[packet_.n_params++] = byte;
      sum_ = static_cast<uint8_t>(sum_ + byte);
      if (packet_.n_params + 2 == length_) state_ = kChecksum;
      return false;
    case kChecksum:
      state_ = kHeader1;
      if (static_cast<uint8_t>(~sum_) != byte) {
        if (counters_.bad_checksum != 0xffff) ++counters_.bad_checksum;
        return false;
      }
      if (counters_.packets != 0xffff) ++counters_.packets;
      return true;
  }
  return false;
}

int16_t LoadFromRaw(uint16_t raw) {
  const int16_t magnitude = static_cast<int16_t>(raw & 0x3ff);
  return (raw & 0x400) ? static_cast<int16_t>(-magnitude) : magnitude;
}

}  // namespace dxl

const char* ServoBusOptions::Validate() const {
  if (id > 253) return "id must be in [0, 253]";
  if (response_timeout_us < 200 || response_timeout_us > 2400) {
    return "response_timeout_us must be in [200, 2400]";
  }
  if (moving_speed > 1023) return "moving_speed must be in [0, 1023]";
  if (fault_after_failures < 1 || fault_after_failures > 100) {
    return "fault_after_failures must be in [1, 100]";
  }
  if (setup_retry_cycles < 1 || setup_retry_cycles > 2000) {
    return "setup_retry_cycles must be in [1, 2000]";
  }
  return nullptr;
}

void ServoBus::RequestSetup(const Calibration& calibration) {
  calibration_ = calibration;
  setup_pending_ = true;
  setup_failed_ = false;
  cycles_since_setup_ = options_.setup_retry_cycles;  // at the next cycle
}

bool ServoBus::StartCycle(uint16_t goal_ticks, uint32_t now_us) {
  Poll(now_us);
  if (busy()) {
    if (counters_.busy_cycles != 0xffff) ++counters_.busy_cycles;
    return false;
  }
  n_steps_ = 0;
  step_ = 0;
  if (setup_pending_ && ++cycles_since_setup_ >= options_.setup_retry_cycles) {
    cycles_since_setup_ = 0;
    setup_failed_ = false;
    steps_[n_steps_++] = kLimits;
    steps_[n_steps_++] = kSpeed;
    steps_[n_steps_++] = kTorque;
  }
  steps_[n_steps_++] = kGoal;
  steps_[n_steps_++] = kRead;
  goal_ticks_ = goal_ticks;
  waiting_ = false;
  return true;
}

size_t ServoBus::TakeTx(uint8_t* out, size_t cap, uint32_t now_us) {
  if (!busy() || waiting_) return 0;
  const uint8_t id = options_.id;
  size_t n = 0;
  switch (steps_[step_]) {
    case kLimits: {
      const uint16_t lo = calibration_.MinTicks();
      const uint16_t hi = calibration_.MaxTicks();
      const uint8_t p[5] = {dxl::kAddrCwAngleLimit, static_cast<uint8_t>(lo & 0xff),
                            static_cast<uint8_t>(lo >> 8), static_cast<uint8_t>(hi & 0xff),
                            static_cast<uint8_t>(hi >> 8)};
      n = dxl::BuildInstruction(id, dxl::kWriteData, p, 5, out, cap);
      break;
    }
    case kSpeed:
      n = dxl::BuildWrite16(id, dxl::kAddrMovingSpeed, options_.moving_speed, out, cap);
      break;
    case kTorque:
      n = dxl::BuildWrite8(id, dxl::kAddrTorqueEnable, 1, out, cap);
      break;
    case kGoal:
      n = dxl::BuildWrite16(id, dxl::kAddrGoalPosition, goal_ticks_, out, cap);
      break;
    case kRead:
      n = dxl::BuildRead(id, dxl::kAddrPresentPosition, dxl::kStateReadLength, out, cap);
      break;
  }
  if (n == 0) return 0;
  parser_.Reset();
  waiting_ = true;
  sent_us_ = now_us;
  if (counters_.transactions != 0xffff) ++counters_.transactions;
  return n;
}

void ServoBus::OnRxByte(uint8_t byte) {
  if (!parser_.Feed(byte) || !waiting_) return;
  const dxl::Packet& p = parser_.packet();
  const bool is_read = steps_[step_] == kRead;
  if (p.id != options_.id || p.n_params != (is_read ? dxl::kStateReadLength : 0)) {
    if (counters_.bad_replies != 0xffff) ++counters_.bad_replies;
    return;  // keep waiting for the right answer until the timeout
  }
  readback_.error = p.code;
  if (is_read) {
    readback_.position_ticks = static_cast<uint16_t>(p.params[0] | (p.params[1] << 8));
    const uint8_t load_at = dxl::kAddrPresentLoad - dxl::kAddrPresentPosition;
    readback_.load =
        dxl::LoadFromRaw(static_cast<uint16_t>(p.params[load_at] | (p.params[load_at + 1] << 8)));
    readback_.temperature_c = p.params[dxl::kAddrPresentTemperature - dxl::kAddrPresentPosition];
  }
  Finish(true);
}

void ServoBus::Poll(uint32_t now_us) {
  if (!waiting_) return;
  if (static_cast<uint32_t>(now_us - sent_us_) < options_.response_timeout_us) return;
  if (counters_.timeouts != 0xffff) ++counters_.timeouts;
  Finish(false);
}

void ServoBus::Finish(bool ok) {
  const Step done = steps_[step_];
  if (ok) {
    failures_ = 0;
  } else if (failures_ < 0xff) {
    ++failures_;
  }
  if (done == kLimits || done == kSpeed || done == kTorque) {
    if (!ok) setup_failed_ = true;
    if (done == kTorque && !setup_failed_) setup_pending_ = false;
  }
  waiting_ = false;
  ++step_;
}

bool ServoBus::fault() const {
  return failures_ >= options_.fault_after_failures || readback_.error != 0 || setup_pending_;
}

}  // namespace firmware
}  // namespace autopilot
