#include "firmware/core/sensors.h"

#include <math.h>

#include "firmware/board.h"

namespace autopilot {
namespace firmware {

namespace {

uint16_t ClampAdc(uint16_t adc) { return adc > kAdcMax ? kAdcMax : adc; }

// Scaled pin voltage, rounded: adc * 5000 mV * scale / 1023.
int32_t ScaledMv(uint16_t adc, uint32_t scale) {
  const uint32_t full_mv = static_cast<uint32_t>(board::kAdcRefV * 1000.0f);
  return static_cast<int32_t>((ClampAdc(adc) * full_mv * scale + kAdcMax / 2) / kAdcMax);
}

int16_t Saturate16(int32_t v) {
  return static_cast<int16_t>(v > 32767 ? 32767 : (v < -32768 ? -32768 : v));
}

int16_t BigEndian(const uint8_t* p) { return static_cast<int16_t>((p[0] << 8) | p[1]); }
int16_t LittleEndian(const uint8_t* p) { return static_cast<int16_t>(p[0] | (p[1] << 8)); }

}  // namespace

uint16_t IrMmFromAdc(uint16_t adc) {
  const float volts = static_cast<float>(ClampAdc(adc)) * board::kAdcRefV / kAdcMax;
  if (volts <= 0.05f) return 0;
  const float mm = 120.8f * powf(volts, -1.058f);
  if (mm > static_cast<float>(kIrMaxMm)) return 0;
  return static_cast<uint16_t>(mm + 0.5f);
}

uint16_t AdcMv(uint16_t adc) { return static_cast<uint16_t>(ScaledMv(adc, 1)); }

uint16_t BatteryMainMv(uint16_t adc) {
  return static_cast<uint16_t>(ScaledMv(adc, static_cast<uint32_t>(board::kBatteryMainDivider)));
}

uint16_t BatteryAuxMv(uint16_t adc) {
  return static_cast<uint16_t>(ScaledMv(adc, static_cast<uint32_t>(board::kBatteryAuxDivider)));
}

int16_t CurrentMaFromAdc(uint16_t adc) { return Saturate16((ScaledMv(adc, 1) - 2500) * 10); }

int16_t BoardTempCdegFromAdc(uint16_t adc) { return Saturate16((ScaledMv(adc, 1) - 500) * 10); }

const char* BumpDebounceOptions::Validate() const {
  if (stable_samples < 1 || stable_samples > 50) return "stable_samples must be in [1, 50]";
  return nullptr;
}

bool BumpDebouncer::Update(bool raw_pressed) {
  if (raw_pressed == pressed_) {
    run_ = 0;
    return pressed_;
  }
  if (++run_ >= options_.stable_samples) {
    pressed_ = raw_pressed;
    run_ = 0;
  }
  return pressed_;
}

void ParseMpuBlock(const uint8_t block[mpu::kBlockSize], int16_t accel[3], int16_t gyro[3]) {
  for (int i = 0; i < 3; ++i) {
    accel[i] = BigEndian(block + 2 * i);
    gyro[i] = BigEndian(block + 8 + 2 * i);  // after the temperature
  }
}

bool ParseAk8963Block(const uint8_t block[mpu::kAkBlockSize], int16_t mag[3]) {
  constexpr uint8_t kDataReady = 0x01;
  constexpr uint8_t kOverflow = 0x08;
  if ((block[0] & kDataReady) == 0 || (block[7] & kOverflow) != 0) return false;
  const int16_t x = LittleEndian(block + 1);
  const int16_t y = LittleEndian(block + 3);
  const int16_t z = LittleEndian(block + 5);
  mag[0] = y;
  mag[1] = x;
  mag[2] = static_cast<int16_t>(z == -32768 ? 32767 : -z);
  return true;
}

}  // namespace firmware
}  // namespace autopilot
