// Conversions of the Mega's raw sensor readings to the link's units, per firmware/board.h:
// SHARP GP2Y0A41 IR ADC -> mm, battery/current/temperature ADC -> mV/mA/cdeg, the bump switch's
// debounce, and the MPU9250/AK8963 register blocks -> raw counts in the accel/gyro axes.
// Units: ADC counts (10-bit, AVcc = 5 V), mm, mV, mA, centi-degrees C, IMU counts.
// Thread-safety: plain functions; BumpDebouncer has one owner.
// Edges: ADC values above 1023 clamp to 1023; an IR reading outside the curve's far end (30 cm)
// or below 0.05 V is 0 ("nothing in range"); readings nearer than 4 cm follow the curve (they are
// near, and a folded-back reading shows as far, as on the real sensor); an AK8963 block with the
// overflow bit or without data-ready is not used.
// Plain C++14 (<math.h> only), no allocation.
#ifndef AUTOPILOT_FIRMWARE_CORE_SENSORS_H_
#define AUTOPILOT_FIRMWARE_CORE_SENSORS_H_

#include <stdint.h>

namespace autopilot {
namespace firmware {

constexpr uint16_t kAdcMax = 1023;
constexpr uint16_t kIrMaxMm = 300;

// d_cm = 12.08 * V^-1.058 (the fit src/sim/mega/mega_model.cpp's IrRangeFromVoltage uses).
uint16_t IrMmFromAdc(uint16_t adc);
uint16_t AdcMv(uint16_t adc);                // at the pin
uint16_t BatteryMainMv(uint16_t adc);        // 1:6 divider
uint16_t BatteryAuxMv(uint16_t adc);         // 1:3 divider
int16_t CurrentMaFromAdc(uint16_t adc);      // ACS712-20A: 2.5 V at 0 A, 100 mV/A
int16_t BoardTempCdegFromAdc(uint16_t adc);  // TMP36: 0.5 V at 0 C, 10 mV/C

struct BumpDebounceOptions {
  uint8_t stable_samples = 3;  // equal raw samples before the state follows, [1, 50] (15 ms)
  const char* Validate() const;
};

class BumpDebouncer {
 public:
  explicit BumpDebouncer(const BumpDebounceOptions& options) : options_(options) {}
  // One raw sample per control tick; returns the debounced state.
  bool Update(bool raw_pressed);
  bool pressed() const { return pressed_; }

 private:
  BumpDebounceOptions options_;
  bool pressed_ = false;
  uint8_t run_ = 0;
};

// MPU9250 registers the firmware uses (register map rev 1.6).
namespace mpu {
constexpr uint8_t kSmplrtDiv = 0x19;
constexpr uint8_t kConfig = 0x1A;
constexpr uint8_t kGyroConfig = 0x1B;
constexpr uint8_t kAccelConfig = 0x1C;
constexpr uint8_t kAccelConfig2 = 0x1D;
constexpr uint8_t kIntPinCfg = 0x37;
constexpr uint8_t kAccelXoutH = 0x3B;  // 14 bytes: accel xyz, temp, gyro xyz, big-endian
constexpr uint8_t kUserCtrl = 0x6A;
constexpr uint8_t kPwrMgmt1 = 0x6B;
constexpr uint8_t kWhoAmI = 0x75;
constexpr uint8_t kWhoAmIValue = 0x71;
constexpr uint8_t kPwrMgmt1Reset = 0x80;
constexpr uint8_t kPwrMgmt1ClockPll = 0x01;
constexpr uint8_t kGyro500Dps = 0x08;   // FS_SEL = 1 (link::kGyroLsbPerDps)
constexpr uint8_t kAccel4G = 0x08;      // AFS_SEL = 1 (link::kAccelLsbPerG)
constexpr uint8_t kDlpf41Hz = 0x03;     // CONFIG and ACCEL_CONFIG2
constexpr uint8_t kSampleDiv200Hz = 4;  // 1 kHz / (1 + 4)
constexpr uint8_t kBypassEnable = 0x02;
constexpr uint8_t kBlockSize = 14;
// AK8963.
constexpr uint8_t kAkWia = 0x00;
constexpr uint8_t kAkWiaValue = 0x48;
constexpr uint8_t kAkSt1 = 0x02;  // 8 bytes from here: ST1, HXL..HZH, ST2
constexpr uint8_t kAkCntl1 = 0x0A;
constexpr uint8_t kAkContinuous2_16Bit = 0x16;  // 100 Hz, 16-bit output
constexpr uint8_t kAkBlockSize = 8;
}  // namespace mpu

// ACCEL_XOUT_H.. block -> accel and gyro counts.
void ParseMpuBlock(const uint8_t block[mpu::kBlockSize], int16_t accel[3], int16_t gyro[3]);
// ST1..ST2 block -> magnetometer counts in the accel/gyro axes (the AK8963's x is the accel's
// y, its y the accel's x, its z the accel's -z). False when not ready or overflowed.
bool ParseAk8963Block(const uint8_t block[mpu::kAkBlockSize], int16_t mag[3]);

}  // namespace firmware
}  // namespace autopilot

#endif  // AUTOPILOT_FIRMWARE_CORE_SENSORS_H_
