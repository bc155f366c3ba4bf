#include "firmware/core/steering.h"

namespace autopilot {
namespace firmware {

namespace {

constexpr uint8_t kMagic0 = 'S';
constexpr uint8_t kMagic1 = 'C';
constexpr uint8_t kBodySize = 10;

int32_t Lerp(int32_t x, int32_t x0, int32_t x1, int32_t y0, int32_t y1) {
  if (x1 == x0) return y0;
  const int32_t num = (x - x0) * (y1 - y0);
  const int32_t den = x1 - x0;
  // Round to nearest (half away from zero): C++ division truncates towards zero.
  const int32_t abs_half = (den < 0 ? -den : den) / 2;
  return y0 + (num + (num < 0 ? -abs_half : abs_half)) / den;
}

}  // namespace

const char* Calibration::Validate() const {
  if (centre_ticks > 4095 || left_ticks > 4095 || right_ticks > 4095) {
    return "servo ticks must be in [0, 4095]";
  }
  if (left_mrad <= 0 || right_mrad >= 0) return "left_mrad must be > 0 and right_mrad < 0";
  const bool left_up = left_ticks > centre_ticks && right_ticks < centre_ticks;
  const bool left_down = left_ticks < centre_ticks && right_ticks > centre_ticks;
  if (!left_up && !left_down) return "centre_ticks must lie strictly between left and right";
  return nullptr;
}

Calibration Calibration::FromMessage(const link::SetCalibration& m) {
  Calibration c;
  c.centre_ticks = m.servo_centre_ticks;
  c.left_ticks = m.servo_left_ticks;
  c.right_ticks = m.servo_right_ticks;
  c.left_mrad = m.steering_left_mrad;
  c.right_mrad = m.steering_right_mrad;
  return c;
}

link::SetCalibration Calibration::ToMessage() const {
  return link::SetCalibration{centre_ticks, left_ticks, right_ticks, left_mrad, right_mrad};
}

uint16_t TicksFromSteering(const Calibration& c, int16_t steering_mrad) {
  int32_t a = steering_mrad;
  if (a > c.left_mrad) a = c.left_mrad;
  if (a < c.right_mrad) a = c.right_mrad;
  const int32_t ticks = a >= 0 ? Lerp(a, 0, c.left_mrad, c.centre_ticks, c.left_ticks)
                               : Lerp(a, 0, c.right_mrad, c.centre_ticks, c.right_ticks);
  return static_cast<uint16_t>(ticks < 0 ? 0 : (ticks > 4095 ? 4095 : ticks));
}

int16_t SteeringFromTicks(const Calibration& c, uint16_t ticks) {
  const bool left_up = c.left_ticks > c.centre_ticks;
  const bool towards_left = left_up ? ticks >= c.centre_ticks : ticks <= c.centre_ticks;
  int32_t a = towards_left ? Lerp(ticks, c.centre_ticks, c.left_ticks, 0, c.left_mrad)
                           : Lerp(ticks, c.centre_ticks, c.right_ticks, 0, c.right_mrad);
  if (a > c.left_mrad) a = c.left_mrad;
  if (a < c.right_mrad) a = c.right_mrad;
  return static_cast<int16_t>(a);
}

void EncodeEepromRecord(const Calibration& c, uint8_t out[kEepromRecordSize]) {
  out[0] = kMagic0;
  out[1] = kMagic1;
  out[2] = kEepromLayoutVersion;
  out[3] = kBodySize;
  link::Writer w(out + 4, kBodySize);
  c.ToMessage().Encode(w);
  const uint16_t crc = link::Crc16(out, 4 + kBodySize);
  out[14] = static_cast<uint8_t>(crc & 0xff);
  out[15] = static_cast<uint8_t>(crc >> 8);
}

EepromResult DecodeEepromRecord(const uint8_t in[kEepromRecordSize], Calibration* out) {
  *out = Calibration();
  bool blank = true;
  for (size_t i = 0; i < kEepromRecordSize; ++i) blank = blank && in[i] == 0xff;
  if (blank) return kEepromBlank;
  if (in[0] != kMagic0 || in[1] != kMagic1 || in[2] != kEepromLayoutVersion || in[3] != kBodySize) {
    return kEepromBadHeader;
  }
  const uint16_t crc = static_cast<uint16_t>(in[14] | (in[15] << 8));
  if (link::Crc16(in, 4 + kBodySize) != crc) return kEepromBadCrc;
  link::SetCalibration m{0, 0, 0, 0, 0};
  link::Reader r(in + 4, kBodySize);
  if (!m.Decode(r)) return kEepromBadHeader;
  const Calibration c = Calibration::FromMessage(m);
  if (c.Validate() != nullptr) return kEepromBadValues;
  *out = c;
  return kEepromOk;
}

}  // namespace firmware
}  // namespace autopilot
