#include "mpu9250_model.h"

#include <algorithm>
#include <cmath>

namespace autopilot::hil {

namespace {

std::int16_t Saturate(double v) {
  return static_cast<std::int16_t>(std::clamp(std::lround(v), -32768L, 32767L));
}

void PutBigEndian(std::uint8_t* at, std::int16_t v) {
  const auto u = static_cast<std::uint16_t>(v);
  at[0] = static_cast<std::uint8_t>(u >> 8);
  at[1] = static_cast<std::uint8_t>(u & 0xff);
}

// MPU-9250 register map: temperature in degC = TEMP_OUT / 333.87 + 21.
constexpr double kTempLsbPerC = 333.87;
constexpr double kTempOffsetC = 21.0;
// AK8963: 0.15 uT/LSB at 16 bit, 0.6 at 14 bit; +-4912 uT measurement range.
constexpr double kMagUtPerLsb16 = 0.15;
constexpr double kMagUtPerLsb14 = 0.6;
constexpr double kMagRangeUt = 4912.0;

}  // namespace

void Mpu9250Model::Reset() {
  regs_.fill(0);
  regs_[mpu9250::kPwrMgmt1] = 0x01;
  regs_[mpu9250::kWhoAmI] = mpu9250::kWhoAmIValue;
  pointer_ = 0;
  first_write_ = true;
}

bool Mpu9250Model::bypass_enabled() const {
  return (regs_[mpu9250::kIntPinCfg] & 0x02) != 0 && (regs_[mpu9250::kUserCtrl] & 0x20) == 0;
}

double Mpu9250Model::accel_lsb_per_g() const {
  return 16384.0 / static_cast<double>(1 << ((regs_[mpu9250::kAccelConfig] >> 3) & 3));
}

double Mpu9250Model::gyro_lsb_per_dps() const {
  return 131.0 / static_cast<double>(1 << ((regs_[mpu9250::kGyroConfig] >> 3) & 3));
}

void Mpu9250Model::Snapshot() {
  const bool asleep = (regs_[mpu9250::kPwrMgmt1] & 0x40) != 0;
  if (asleep) return;  // the data registers keep the last sample
  const std::uint8_t disabled = regs_[mpu9250::kPwrMgmt2];  // bits 5..3 accel, 2..0 gyro
  for (int i = 0; i < 3; ++i) {
    const bool accel_off = (disabled >> (5 - i)) & 1;
    const bool gyro_off = (disabled >> (2 - i)) & 1;
    PutBigEndian(&regs_[mpu9250::kAccelXoutH + 2u * static_cast<unsigned>(i)],
                 accel_off ? 0 : Saturate(truth_.accel_g[i] * accel_lsb_per_g()));
    PutBigEndian(&regs_[mpu9250::kGyroXoutH + 2u * static_cast<unsigned>(i)],
                 gyro_off ? 0 : Saturate(truth_.gyro_dps[i] * gyro_lsb_per_dps()));
  }
  PutBigEndian(&regs_[mpu9250::kTempOutH],
               Saturate((truth_.temperature_c - kTempOffsetC) * kTempLsbPerC));
  regs_[mpu9250::kIntStatus] |= 0x01;  // RAW_DATA_RDY
}

bool Mpu9250Model::Address(bool read, core::TimeUs /*now_us*/) {
  ++counters_.transactions;
  first_write_ = true;
  if (read) Snapshot();
  return true;
}

bool Mpu9250Model::Write(std::uint8_t byte, core::TimeUs /*now_us*/) {
  ++counters_.bytes_written;
  if (first_write_) {
    pointer_ = byte & 0x7f;
    first_write_ = false;
    return true;
  }
  const std::uint8_t reg = pointer_;
  pointer_ = static_cast<std::uint8_t>((pointer_ + 1) & 0x7f);
  const bool read_only = reg == mpu9250::kWhoAmI || reg == mpu9250::kIntStatus ||
                         (reg >= mpu9250::kAccelXoutH && reg < 0x61);
  if (read_only) return true;
  if (reg == mpu9250::kPwrMgmt1 && (byte & 0x80)) {
    Reset();  // H_RESET; the bit clears itself
    return true;
  }
  regs_[reg] = byte;
  return true;
}

std::uint8_t Mpu9250Model::Read(core::TimeUs /*now_us*/) {
  ++counters_.bytes_read;
  const std::uint8_t v = regs_[pointer_];
  if (pointer_ == mpu9250::kIntStatus) regs_[mpu9250::kIntStatus] = 0;  // cleared on read
  pointer_ = static_cast<std::uint8_t>((pointer_ + 1) & 0x7f);
  return v;
}

Ak8963Model::Ak8963Model(const Mpu9250Model* host, const Ak8963Options& options)
    : host_(host), options_(options) {
  Reset();
}

void Ak8963Model::Reset() {
  regs_.fill(0);
  regs_[ak8963::kWia] = ak8963::kWiaValue;
  regs_[1] = 0x9A;  // INFO
  pointer_ = 0;
  first_write_ = true;
  next_sample_us_ = -1;
}

void Ak8963Model::Measure() {
  const double ut_per_lsb = output_16bit() ? kMagUtPerLsb16 : kMagUtPerLsb14;
  const ImuTruth& t = host_->truth();
  // The AK8963's axes in the MPU9250 package (product specification, axis orientation).
  const double field[3] = {t.mag_ut[1], t.mag_ut[0], -t.mag_ut[2]};
  bool overflow = false;
  for (int i = 0; i < 3; ++i) {
    // The chip outputs unadjusted counts; the ASA factor is for the reader to apply.
    const double adjust = (options_.sensitivity_adjust[i] - 128) / 256.0 + 1.0;
    overflow = overflow || std::abs(field[i]) > kMagRangeUt;
    const auto v = static_cast<std::uint16_t>(Saturate(field[i] / (ut_per_lsb * adjust)));
    regs_[ak8963::kHxl + 2u * static_cast<unsigned>(i)] = static_cast<std::uint8_t>(v & 0xff);
    regs_[ak8963::kHxl + 2u * static_cast<unsigned>(i) + 1u] = static_cast<std::uint8_t>(v >> 8);
  }
  if (regs_[ak8963::kSt1] & 0x01) regs_[ak8963::kSt1] |= 0x02;  // DOR: the last one was unread
  regs_[ak8963::kSt1] |= 0x01;                                  // DRDY
  regs_[ak8963::kSt2] =
      static_cast<std::uint8_t>((overflow ? 0x08 : 0) | (output_16bit() ? 0x10 : 0));
}

void Ak8963Model::Update(core::TimeUs now_us) {
  core::DurationUs period_us = 0;
  switch (mode()) {
    case 0x2:
      period_us = 125000;  // continuous 1: 8 Hz
      break;
    case 0x6:
      period_us = 10000;  // continuous 2: 100 Hz
      break;
    case 0x1:
      period_us = 7200;  // single measurement: max 7.2 ms
      break;
    default:
      return;
  }
  if (next_sample_us_ < 0) next_sample_us_ = now_us + period_us;
  while (next_sample_us_ >= 0 && now_us >= next_sample_us_) {
    Measure();
    if (mode() == 0x1) {
      regs_[ak8963::kCntl1] &= 0xf0;  // back to power-down
      next_sample_us_ = -1;
    } else {
      next_sample_us_ += period_us;
    }
  }
}

bool Ak8963Model::Address(bool /*read*/, core::TimeUs now_us) {
  if (!host_->bypass_enabled()) {
    ++counters_.nacked_addresses;
    return false;
  }
  ++counters_.transactions;
  first_write_ = true;
  Update(now_us);
  return true;
}

bool Ak8963Model::Write(std::uint8_t byte, core::TimeUs now_us) {
  ++counters_.bytes_written;
  if (first_write_) {
    pointer_ = byte & 0x1f;
    first_write_ = false;
    return true;
  }
  const std::uint8_t reg = pointer_;
  pointer_ = static_cast<std::uint8_t>((pointer_ + 1) & 0x1f);
  if (reg == ak8963::kCntl1) {
    regs_[reg] = byte & 0x1f;
    next_sample_us_ = -1;
    Update(now_us);
  } else if (reg == ak8963::kCntl2) {
    if (byte & 0x01) Reset();  // SRST
  } else if (reg == 0x0C || reg == 0x0F) {
    regs_[reg] = byte;  // ASTC, I2CDIS
  }
  return true;
}

std::uint8_t Ak8963Model::Read(core::TimeUs now_us) {
  ++counters_.bytes_read;
  const std::uint8_t reg = pointer_;
  pointer_ = static_cast<std::uint8_t>((pointer_ + 1) & 0x1f);
  if (reg >= ak8963::kAsax && reg < ak8963::kAsax + 3) {
    // The fuse ROM reads only in fuse-ROM access mode.
    return mode() == 0xF ? options_.sensitivity_adjust[reg - ak8963::kAsax] : 0;
  }
  const std::uint8_t v = regs_[reg];
  if (reg == ak8963::kSt2) {
    // Reading ST2 ends the data read: DRDY and DOR clear, the next sample may come.
    regs_[ak8963::kSt1] = 0;
    Update(now_us);
  }
  return v;
}

}  // namespace autopilot::hil
