#include "dynamixel_model.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace autopilot::hil {

namespace {

constexpr std::size_t kMaxGoalWrites = 1 << 16;  // a long test's worth; later writes are dropped
constexpr double kRpmPerSpeedUnit = 0.114;
constexpr double kTicksPerRev = 4096.0;

std::uint8_t Checksum(std::uint8_t id, std::uint8_t length, const std::uint8_t* rest,
                      std::size_t n) {
  unsigned sum = id + length;
  for (std::size_t i = 0; i < n; ++i) sum += rest[i];
  return static_cast<std::uint8_t>(~sum & 0xff);
}

bool IsReadOnly(std::size_t addr) {
  return addr <= mx28::kFirmwareVersion ||
         (addr >= mx28::kPresentPosition && addr <= mx28::kMoving) || addr == 19 || addr == 23 ||
         (addr >= 50 && addr < mx28::kGoalAcceleration);
}

}  // namespace

core::Status Mx28Options::Validate() const {
  if (id > 252) return core::InvalidArgumentError("Mx28Options.id must be in [0, 252]");
  if (!(max_speed_rpm > 0 && max_speed_rpm <= 120)) {
    return core::InvalidArgumentError("Mx28Options.max_speed_rpm must be in (0, 120]");
  }
  if (initial_position_ticks > 4095) {
    return core::InvalidArgumentError("Mx28Options.initial_position_ticks must be <= 4095");
  }
  return core::Status::Ok();
}

Mx28Model::Mx28Model(const Mx28Options& options) : options_(options) {
  position_ticks_ = options_.initial_position_ticks;
  Defaults();
}

void Mx28Model::Defaults() {
  table_.fill(0);
  WriteWord(mx28::kModelNumber, 29);
  table_[mx28::kFirmwareVersion] = 30;
  table_[mx28::kId] = options_.id;
  table_[mx28::kBaudRate] = 1;  // 1 Mbps
  table_[mx28::kReturnDelayTime] = 250;
  WriteWord(mx28::kCwAngleLimit, 0);
  WriteWord(mx28::kCcwAngleLimit, 4095);
  table_[mx28::kTemperatureLimit] = 80;
  table_[mx28::kMinVoltageLimit] = 60;
  table_[mx28::kMaxVoltageLimit] = 160;
  WriteWord(mx28::kMaxTorque, 1023);
  table_[mx28::kStatusReturnLevel] = 2;
  table_[mx28::kAlarmLed] = 36;
  table_[mx28::kShutdown] = 36;
  table_[26] = 0;   // D gain
  table_[27] = 0;   // I gain
  table_[28] = 32;  // P gain
  const auto pos = static_cast<std::uint16_t>(std::lround(position_ticks_));
  WriteWord(mx28::kGoalPosition, pos);
  WriteWord(mx28::kTorqueLimit, 1023);
  WriteWord(mx28::kPresentPosition, pos);
  table_[mx28::kPresentVoltage] = options_.voltage_dv;
  table_[mx28::kPresentTemperature] = options_.temperature_c;
  WriteWord(mx28::kPunch, 0);
  registered_.clear();
}

void Mx28Model::PowerCycle() {
  const std::uint8_t v = table_[mx28::kPresentVoltage];
  const std::uint8_t t = table_[mx28::kPresentTemperature];
  Defaults();
  table_[mx28::kPresentVoltage] = v;
  table_[mx28::kPresentTemperature] = t;
  state_ = ParseState::kHeader1;
}

void Mx28Model::WriteWord(std::uint8_t addr, std::uint16_t v) {
  table_[addr] = static_cast<std::uint8_t>(v & 0xff);
  table_[addr + 1u] = static_cast<std::uint8_t>(v >> 8);
}

std::uint8_t Mx28Model::ReadByte(std::uint8_t addr) const {
  return addr < mx28::kTableSize ? table_[addr] : 0;
}

std::uint16_t Mx28Model::ReadWord(std::uint8_t addr) const {
  return static_cast<std::uint16_t>(ReadByte(addr) |
                                    (ReadByte(static_cast<std::uint8_t>(addr + 1)) << 8));
}

void Mx28Model::SetLoad(int load) {
  const int magnitude = std::min(std::abs(load), 1023);
  WriteWord(mx28::kPresentLoad, static_cast<std::uint16_t>(magnitude | (load < 0 ? 0x400 : 0)));
}

std::uint8_t Mx28Model::HardwareErrors() const {
  std::uint8_t e = 0;
  const std::uint8_t v = table_[mx28::kPresentVoltage];
  if (v < table_[mx28::kMinVoltageLimit] || v > table_[mx28::kMaxVoltageLimit]) {
    e |= mx28::kErrorVoltage;
  }
  if (table_[mx28::kPresentTemperature] > table_[mx28::kTemperatureLimit]) {
    e |= mx28::kErrorOverheating;
  }
  if (overload_) e |= mx28::kErrorOverload;
  return e;
}

void Mx28Model::Advance(core::TimeUs now_us) {
  if (last_advance_us_ < 0 || now_us <= last_advance_us_) {
    last_advance_us_ = std::max(last_advance_us_, now_us);
    return;
  }
  const double dt_s = core::ToSeconds(now_us - last_advance_us_);
  last_advance_us_ = now_us;
  const bool wheel_mode = ReadWord(mx28::kCwAngleLimit) == 0 && ReadWord(mx28::kCcwAngleLimit) == 0;
  const bool shutdown = (HardwareErrors() & table_[mx28::kShutdown]) != 0;
  bool moving = false;
  double speed_rpm = 0;
  if (torque_enabled() && !wheel_mode && !shutdown) {
    const std::uint16_t speed_units = ReadWord(mx28::kMovingSpeed) & 0x3ff;
    speed_rpm = speed_units == 0 ? options_.max_speed_rpm
                                 : std::min(speed_units * kRpmPerSpeedUnit, options_.max_speed_rpm);
    const double step = speed_rpm / 60.0 * kTicksPerRev * dt_s;
    const double goal = ReadWord(mx28::kGoalPosition);
    const double error = goal - position_ticks_;
    if (std::abs(error) <= step) {
      position_ticks_ = goal;
    } else {
      position_ticks_ += error > 0 ? step : -step;
      moving = true;
    }
  }
  const auto pos = static_cast<std::uint16_t>(std::clamp(std::lround(position_ticks_), 0L, 4095L));
  WriteWord(mx28::kPresentPosition, pos);
  const double goal = ReadWord(mx28::kGoalPosition);
  const auto speed = static_cast<std::uint16_t>(
      moving ? std::min(std::lround(speed_rpm / kRpmPerSpeedUnit), 1023L) : 0L);
  // Bit 10 = CW (decreasing position).
  WriteWord(mx28::kPresentSpeed,
            static_cast<std::uint16_t>(speed | (moving && goal < position_ticks_ ? 0x400 : 0)));
  table_[mx28::kMoving] = moving ? 1 : 0;
}

void Mx28Model::Receive(std::uint8_t byte, core::TimeUs now_us, std::vector<std::uint8_t>* reply) {
  ++counters_.bytes;
  switch (state_) {
    case ParseState::kHeader1:
      if (byte == 0xFF) state_ = ParseState::kHeader2;
      break;
    case ParseState::kHeader2:
      state_ = byte == 0xFF ? ParseState::kId : ParseState::kHeader1;
      break;
    case ParseState::kId:
      if (byte == 0xFF) break;  // a third 0xFF: still in the header
      id_ = byte;
      state_ = ParseState::kLength;
      break;
    case ParseState::kLength:
      if (byte < 2) {
        ++counters_.malformed;
        state_ = ParseState::kHeader1;
        break;
      }
      length_ = byte;
      body_size_ = 0;
      state_ = ParseState::kBody;
      break;
    case ParseState::kBody:
      body_[body_size_++] = byte;
      if (body_size_ == length_) {
        state_ = ParseState::kHeader1;
        Execute(now_us, reply);
      }
      break;
  }
}

void Mx28Model::Execute(core::TimeUs now_us, std::vector<std::uint8_t>* reply) {
  const bool for_me = id_ == table_[mx28::kId];
  const bool broadcast = id_ == mx28::kBroadcastId;
  const std::size_t n_params = length_ - 2u;
  const std::uint8_t instruction = body_[0];
  const std::uint8_t* params = body_.data() + 1;
  const std::uint8_t checksum = body_[length_ - 1u];
  if (Checksum(id_, length_, body_.data(), length_ - 1u) != checksum) {
    ++counters_.checksum_errors;
    if (for_me) Answer(mx28::kErrorChecksum, nullptr, 0, false, false, reply);
    return;
  }
  ++counters_.packets;
  if (!for_me && !broadcast && instruction != mx28::kSyncWrite) return;
  ++counters_.packets_for_me;
  Advance(now_us);
  switch (instruction) {
    case mx28::kPing:
      if (for_me) Answer(0, nullptr, 0, false, true, reply);
      return;
    case mx28::kRead: {
      if (n_params != 2 || params[0] >= mx28::kTableSize ||
          params[0] + static_cast<std::size_t>(params[1]) > mx28::kTableSize) {
        ++counters_.malformed;
        if (for_me) Answer(mx28::kErrorRange, nullptr, 0, true, false, reply);
        return;
      }
      ++counters_.reads;
      if (for_me) Answer(0, table_.data() + params[0], params[1], true, false, reply);
      return;
    }
    case mx28::kWrite:
    case mx28::kRegWrite: {
      if (n_params < 2) {
        ++counters_.malformed;
        if (for_me) Answer(mx28::kErrorInstruction, nullptr, 0, false, false, reply);
        return;
      }
      std::uint8_t error = 0;
      if (instruction == mx28::kWrite) {
        ++counters_.writes;
        error = ApplyWrite(params[0], params + 1, n_params - 1, now_us);
      } else {
        registered_.assign(params, params + n_params);
        table_[mx28::kRegistered] = 1;
      }
      if (for_me) Answer(error, nullptr, 0, false, false, reply);
      return;
    }
    case mx28::kAction: {
      if (registered_.empty()) {
        if (for_me) Answer(mx28::kErrorInstruction, nullptr, 0, false, false, reply);
        return;
      }
      const std::uint8_t error =
          ApplyWrite(registered_[0], registered_.data() + 1, registered_.size() - 1, now_us);
      registered_.clear();
      table_[mx28::kRegistered] = 0;
      if (for_me) Answer(error, nullptr, 0, false, false, reply);
      return;
    }
    case mx28::kFactoryReset:
      options_.id = 1;
      Defaults();
      if (for_me) Answer(0, nullptr, 0, false, false, reply);
      return;
    case mx28::kSyncWrite: {
      // Parameters: start address, data length L, then (id, L bytes) per servo.
      if (!broadcast || n_params < 2) {
        ++counters_.malformed;
        return;
      }
      const std::size_t len = params[1];
      if ((n_params - 2) % (len + 1) != 0) {
        ++counters_.malformed;
        return;
      }
      for (std::size_t at = 2; at + len + 1 <= n_params; at += len + 1) {
        if (params[at] == table_[mx28::kId]) {
          ++counters_.writes;
          ApplyWrite(params[0], params + at + 1, len, now_us);
        }
      }
      return;
    }
    case mx28::kBulkRead: {
      // Parameters: 0x00, then (length, id, address) per servo. Only the first servo in the list
      // answers right away; later ones wait for the previous answers, which this bus never has.
      if (!broadcast || n_params < 4 || (n_params - 1) % 3 != 0) {
        ++counters_.malformed;
        return;
      }
      const std::uint8_t len = params[1];
      const std::uint8_t addr = params[3];
      if (params[2] == table_[mx28::kId] &&
          addr + static_cast<std::size_t>(len) <= mx28::kTableSize) {
        ++counters_.reads;
        Answer(0, table_.data() + addr, len, true, false, reply);
      }
      return;
    }
    default:
      if (for_me) Answer(mx28::kErrorInstruction, nullptr, 0, false, false, reply);
      return;
  }
}

std::uint8_t Mx28Model::ApplyWrite(std::uint8_t addr, const std::uint8_t* data, std::size_t n,
                                   core::TimeUs now_us) {
  if (addr + n > mx28::kTableSize) return mx28::kErrorRange;
  auto next = table_;
  const bool locked = table_[mx28::kLock] != 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = addr + i;
    if (IsReadOnly(a) || (locked && a < 24)) return mx28::kErrorRange;
    next[a] = data[i];
  }
  const auto word = [&next](std::size_t a) {
    return static_cast<std::uint16_t>(next[a] | (next[a + 1] << 8));
  };
  // Range checks of the MX-28 e-manual; a refused write changes nothing.
  if (next[mx28::kId] > 252 || next[mx28::kReturnDelayTime] > 254 ||
      word(mx28::kCwAngleLimit) > 4095 || word(mx28::kCcwAngleLimit) > 4095 ||
      word(mx28::kMaxTorque) > 1023 || next[mx28::kStatusReturnLevel] > 2 ||
      next[mx28::kTorqueEnable] > 1 || next[mx28::kLed] > 1 || word(mx28::kGoalPosition) > 4095 ||
      word(mx28::kMovingSpeed) > 2047 || word(mx28::kTorqueLimit) > 1023 || next[mx28::kLock] > 1 ||
      word(mx28::kPunch) > 1023) {
    return mx28::kErrorRange;
  }
  std::uint8_t error = 0;
  const bool goal_written = addr <= mx28::kGoalPosition + 1 && addr + n > mx28::kGoalPosition;
  if (goal_written) {
    const std::uint16_t cw = word(mx28::kCwAngleLimit);
    const std::uint16_t ccw = word(mx28::kCcwAngleLimit);
    const std::uint16_t goal = word(mx28::kGoalPosition);
    const bool wheel_mode = cw == 0 && ccw == 0;
    if (!wheel_mode && (goal < cw || goal > ccw)) {
      // Beyond a joint limit: the servo flags it and holds the limit.
      error |= mx28::kErrorAngleLimit;
      const std::uint16_t clamped = std::clamp(goal, cw, ccw);
      next[mx28::kGoalPosition] = static_cast<std::uint8_t>(clamped & 0xff);
      next[mx28::kGoalPosition + 1u] = static_cast<std::uint8_t>(clamped >> 8);
    }
  }
  table_ = next;
  if (goal_written && goal_writes_.size() < kMaxGoalWrites) {
    goal_writes_.push_back({now_us, goal_position_ticks()});
  }
  return error;
}

void Mx28Model::Answer(std::uint8_t error, const std::uint8_t* params, std::size_t n, bool is_read,
                       bool is_ping, std::vector<std::uint8_t>* reply) {
  const std::uint8_t level = table_[mx28::kStatusReturnLevel];
  if (!is_ping && (level == 0 || (level == 1 && !is_read))) return;
  ++counters_.status_packets;
  const std::uint8_t id = table_[mx28::kId];
  const auto length = static_cast<std::uint8_t>(n + 2);
  const std::size_t start = reply->size();
  reply->push_back(0xFF);
  reply->push_back(0xFF);
  reply->push_back(id);
  reply->push_back(length);
  reply->push_back(static_cast<std::uint8_t>(error | HardwareErrors()));
  for (std::size_t i = 0; i < n; ++i) reply->push_back(params[i]);
  reply->push_back(Checksum(id, length, reply->data() + start + 4, n + 1));
}

}  // namespace autopilot::hil
