// Steering calibration of the MX-28: front-wheel angle <-> servo position ticks (piecewise
// linear through right, centre and left), and its EEPROM record with a CRC.
// Units: angles in mrad (positive left, base_link), positions in MX-28 ticks (0..4095,
// 0.088 deg/tick).
// Thread-safety: plain functions and values.
// Edges: angles beyond the calibrated limits clamp to them; a blank (all 0xff) or corrupt EEPROM
// record (bad magic, version, CRC, or values that fail Validate) yields the defaults.
// Plain C++14, no allocation.
#ifndef AUTOPILOT_FIRMWARE_CORE_STEERING_H_
#define AUTOPILOT_FIRMWARE_CORE_STEERING_H_

#include <stddef.h>
#include <stdint.h>

#include "firmware/link_protocol.h"

namespace autopilot {
namespace firmware {

// Defaults match the simulator's servo (src/sim/mega: centre 2048, 750 ticks per rad).
struct Calibration {
  uint16_t centre_ticks = 2048;  // straight ahead, [0, 4095]
  uint16_t left_ticks = 2348;    // at left_mrad, [0, 4095], on the other side of centre from right
  uint16_t right_ticks = 1748;   // at right_mrad, [0, 4095]
  int16_t left_mrad = 400;       // > 0
  int16_t right_mrad = -400;     // < 0
  const char* Validate() const;
  static Calibration FromMessage(const link::SetCalibration& m);
  link::SetCalibration ToMessage() const;
  // The MX-28 CW/CCW angle limits (addresses 6 and 8): the lower and higher of left/right.
  uint16_t MinTicks() const { return left_ticks < right_ticks ? left_ticks : right_ticks; }
  uint16_t MaxTicks() const { return left_ticks < right_ticks ? right_ticks : left_ticks; }
};

uint16_t TicksFromSteering(const Calibration& c, int16_t steering_mrad);
int16_t SteeringFromTicks(const Calibration& c, uint16_t ticks);

// EEPROM record at kEepromCalibrationAddress: magic "SC", layout version, length, the 10
// calibration bytes (SetCalibration's encoding), CRC-16/CCITT-FALSE (little-endian) over the rest.
constexpr uint16_t kEepromCalibrationAddress = 0;
constexpr size_t kEepromRecordSize = 16;
constexpr uint8_t kEepromLayoutVersion = 1;

enum EepromResult : uint8_t {
  kEepromOk = 0,
  kEepromBlank,      // never written
  kEepromBadHeader,  // magic, version or length
  kEepromBadCrc,
  kEepromBadValues,  // CRC fine but Validate fails
};

void EncodeEepromRecord(const Calibration& c, uint8_t out[kEepromRecordSize]);
// On any result but kEepromOk, `*out` is the defaults.
EepromResult DecodeEepromRecord(const uint8_t in[kEepromRecordSize], Calibration* out);

}  // namespace firmware
}  // namespace autopilot

#endif  // AUTOPILOT_FIRMWARE_CORE_STEERING_H_
