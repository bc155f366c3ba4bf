// The Jetson <-> Arduino Mega link: frames, message layouts and their encoding. One header,
// compiled by avr-gcc (C++14, avr-libc: only <stdint.h>/<stddef.h>) for the firmware and by the
// host compiler for the drivers and the simulator, so both ends share one definition.
//
// Wire (Serial0, USB, 500000 baud 8N1: exact from the Mega's 16 MHz clock with U2X):
//   frame   = COBS(payload || crc16_le) 0x00
//   payload = version:u8 type:u8 seq:u16le body...
//   crc16   = CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over the payload
// COBS removes every 0x00 from the frame body, so 0x00 always ends a frame and a receiver
// resynchronises at the next 0x00 after any damage. All integers little-endian.
// Units are in the field names (mm, mrad, mv, ma, cdeg, us, ticks); IMU values are raw counts
// of the MPU9250 at the ranges below.
#ifndef AUTOPILOT_FIRMWARE_LINK_PROTOCOL_H_
#define AUTOPILOT_FIRMWARE_LINK_PROTOCOL_H_

#include <stddef.h>
#include <stdint.h>

namespace autopilot {
namespace link {

constexpr uint8_t kProtocolVersion = 1;
constexpr uint32_t kBaud = 500000;
constexpr size_t kHeaderSize = 4;
constexpr size_t kMaxBody = 64;
constexpr size_t kMaxPayload = kHeaderSize + kMaxBody;
constexpr size_t kCrcSize = 2;
// COBS adds one byte per 254 and one at the start; plus the 0x00 delimiter.
constexpr size_t kMaxFrame = kMaxPayload + kCrcSize + 2 + 1;

// MPU9250 ranges the firmware configures, and the counts per unit they give.
constexpr float kAccelLsbPerG = 8192.0f;  // +-4 g
constexpr float kGyroLsbPerDps = 65.5f;   // +-500 deg/s
constexpr float kMagUtPerLsb = 0.15f;     // AK8963, 16-bit output
constexpr float kStandardGravityMps2 = 9.80665f;

enum MsgType : uint8_t {
  // host -> firmware
  kDriveCommand = 0x01,
  kClearLatch = 0x02,
  kSetCalibration = 0x03,
  kSetConfig = 0x04,
  // firmware -> host
  kHello = 0x80,
  kTelemetry = 0x81,
};

enum FirmwareState : uint8_t {
  kDisarmed = 0,     // after reset: motor off until the host arms
  kArmed = 1,        // following drive commands
  kFailsafe = 2,     // no valid drive command within the timeout: motor off, steering centred
  kStopLatched = 3,  // bump or IR: stopped until the host clears and the condition is gone
};

enum FaultBit : uint8_t {
  kFaultBump = 1 << 0,
  kFaultIrLeft = 1 << 1,
  kFaultIrCentre = 1 << 2,
  kFaultIrRight = 1 << 3,
  kFaultLinkTimeout = 1 << 4,
  kFaultImu = 1 << 5,
  kFaultServo = 1 << 6,
  kFaultWatchdogReset = 1 << 7,
};

enum DriveFlag : uint8_t {
  kDriveArm = 1 << 0,    // arm (or stay armed); without it the firmware disarms
  kDriveBrake = 1 << 1,  // brake (both L298 inputs high) rather than coast at zero duty
};

// ---- byte order helpers ----
class Writer {
 public:
  Writer(uint8_t* buf, size_t capacity) : buf_(buf), cap_(capacity), n_(0), ok_(true) {}
  void U8(uint8_t v) {
    if (n_ + 1 > cap_) {
      ok_ = false;
      return;
    }
    buf_[n_++] = v;
  }
  void U16(uint16_t v) {
    U8(static_cast<uint8_t>(v & 0xff));
    U8(static_cast<uint8_t>(v >> 8));
  }
  void I16(int16_t v) { U16(static_cast<uint16_t>(v)); }
  void U32(uint32_t v) {
    U16(static_cast<uint16_t>(v & 0xffff));
    U16(static_cast<uint16_t>(v >> 16));
  }
  size_t size() const { return n_; }
  bool ok() const { return ok_; }

 private:
  uint8_t* buf_;
  size_t cap_;
  size_t n_;
  bool ok_;
};

class Reader {
 public:
  Reader(const uint8_t* buf, size_t n) : buf_(buf), n_(n), i_(0), ok_(true) {}
  uint8_t U8() {
    if (i_ + 1 > n_) {
      ok_ = false;
      return 0;
    }
    return buf_[i_++];
  }
  uint16_t U16() {
    const uint16_t lo = U8();
    const uint16_t hi = U8();
    return static_cast<uint16_t>(lo | (hi << 8));
  }
  int16_t I16() { return static_cast<int16_t>(U16()); }
  uint32_t U32() {
    const uint32_t lo = U16();
    const uint32_t hi = U16();
    return lo | (hi << 16);
  }
  // True when every read was in bounds and the whole buffer was consumed.
  bool done() const { return ok_ && i_ == n_; }

 private:
  const uint8_t* buf_;
  size_t n_;
  size_t i_;
  bool ok_;
};

// ---- messages ----
struct DriveCommand {
  static constexpr uint8_t kType = kDriveCommand;
  int16_t speed_mmps;     // signed, base_link x
  int16_t steering_mrad;  // front-wheel angle, positive left
  uint8_t flags;          // DriveFlag bits
  void Encode(Writer& w) const {
    w.I16(speed_mmps);
    w.I16(steering_mrad);
    w.U8(flags);
  }
  bool Decode(Reader& r) {
    speed_mmps = r.I16();
    steering_mrad = r.I16();
    flags = r.U8();
    return r.done();
  }
};

struct ClearLatch {
  static constexpr uint8_t kType = kClearLatch;
  uint8_t faults;  // FaultBit bits to clear (cleared only once the condition is gone)
  void Encode(Writer& w) const { w.U8(faults); }
  bool Decode(Reader& r) {
    faults = r.U8();
    return r.done();
  }
};

struct SetCalibration {
  static constexpr uint8_t kType = kSetCalibration;
  uint16_t servo_centre_ticks;  // MX-28 goal position for straight ahead, 0..4095
  uint16_t servo_left_ticks;    // at steering_left_mrad
  uint16_t servo_right_ticks;   // at steering_right_mrad
  int16_t steering_left_mrad;   // > 0
  int16_t steering_right_mrad;  // < 0
  void Encode(Writer& w) const {
    w.U16(servo_centre_ticks);
    w.U16(servo_left_ticks);
    w.U16(servo_right_ticks);
    w.I16(steering_left_mrad);
    w.I16(steering_right_mrad);
  }
  bool Decode(Reader& r) {
    servo_centre_ticks = r.U16();
    servo_left_ticks = r.U16();
    servo_right_ticks = r.U16();
    steering_left_mrad = r.I16();
    steering_right_mrad = r.I16();
    return r.done();
  }
};

struct SetConfig {
  static constexpr uint8_t kType = kSetConfig;
  uint16_t failsafe_timeout_ms;  // bounded by the firmware to [50, 1000]
  uint16_t ir_stop_mm;           // IR nearer than this while moving towards it -> stop
  void Encode(Writer& w) const {
    w.U16(failsafe_timeout_ms);
    w.U16(ir_stop_mm);
  }
  bool Decode(Reader& r) {
    failsafe_timeout_ms = r.U16();
    ir_stop_mm = r.U16();
    return r.done();
  }
};

struct Hello {
  static constexpr uint8_t kType = kHello;
  uint8_t protocol_version;
  uint8_t firmware_major;
  uint8_t firmware_minor;
  uint8_t firmware_patch;
  uint8_t reset_cause;  // MCUSR bits at boot (power-on, external, brown-out, watchdog)
  void Encode(Writer& w) const {
    w.U8(protocol_version);
    w.U8(firmware_major);
    w.U8(firmware_minor);
    w.U8(firmware_patch);
    w.U8(reset_cause);
  }
  bool Decode(Reader& r) {
    protocol_version = r.U8();
    firmware_major = r.U8();
    firmware_minor = r.U8();
    firmware_patch = r.U8();
    reset_cause = r.U8();
    return r.done();
  }
};

// 100 Hz, firmware -> host.
struct Telemetry {
  static constexpr uint8_t kType = kTelemetry;
  uint32_t time_us;           // firmware clock (micros(), wraps)
  uint8_t state;              // FirmwareState
  uint8_t faults;             // FaultBit bits active or latched
  uint16_t last_command_seq;  // seq of the last valid drive command
  int16_t accel_raw[3];       // MPU9250 body axes, kAccelLsbPerG
  int16_t gyro_raw[3];        // kGyroLsbPerDps
  int16_t mag_raw[3];         // AK8963 counts remapped to the accel/gyro axes, kMagUtPerLsb
  uint16_t ir_mm[3];          // left, centre, right; 0 = nothing in range
  uint8_t bump;               // debounced bump switch, 1 = pressed
  uint16_t battery_main_mv;   // 6S pack
  uint16_t battery_aux_mv;    // 3S pack
  int16_t current_ma;
  int16_t board_temp_cdeg;
  uint16_t servo_position_ticks;
  int16_t servo_load;  // MX-28 present load, signed
  uint8_t servo_temp_c;
  uint8_t servo_error;          // MX-28 status error bits
  int16_t motor_duty_permille;  // signed, -1000..1000
  uint16_t loop_time_max_us;    // worst control-loop time since the last telemetry
  uint16_t loop_overruns;       // control loops that overran since boot
  uint16_t rx_bad_frames;       // host frames rejected since boot
  void Encode(Writer& w) const {
    w.U32(time_us);
    w.U8(state);
    w.U8(faults);
    w.U16(last_command_seq);
    for (int i = 0; i < 3; ++i) w.I16(accel_raw[i]);
    for (int i = 0; i < 3; ++i) w.I16(gyro_raw[i]);
    for (int i = 0; i < 3; ++i) w.I16(mag_raw[i]);
    for (int i = 0; i < 3; ++i) w.U16(ir_mm[i]);
    w.U8(bump);
    w.U16(battery_main_mv);
    w.U16(battery_aux_mv);
    w.I16(current_ma);
    w.I16(board_temp_cdeg);
    w.U16(servo_position_ticks);
    w.I16(servo_load);
    w.U8(servo_temp_c);
    w.U8(servo_error);
    w.I16(motor_duty_permille);
    w.U16(loop_time_max_us);
    w.U16(loop_overruns);
    w.U16(rx_bad_frames);
  }
  bool Decode(Reader& r) {
    time_us = r.U32();
    state = r.U8();
    faults = r.U8();
    last_command_seq = r.U16();
    for (int i = 0; i < 3; ++i) accel_raw[i] = r.I16();
    for (int i = 0; i < 3; ++i) gyro_raw[i] = r.I16();
    for (int i = 0; i < 3; ++i) mag_raw[i] = r.I16();
    for (int i = 0; i < 3; ++i) ir_mm[i] = r.U16();
    bump = r.U8();
    battery_main_mv = r.U16();
    battery_aux_mv = r.U16();
    current_ma = r.I16();
    board_temp_cdeg = r.I16();
    servo_position_ticks = r.U16();
    servo_load = r.I16();
    servo_temp_c = r.U8();
    servo_error = r.U8();
    motor_duty_permille = r.I16();
    loop_time_max_us = r.U16();
    loop_overruns = r.U16();
    rx_bad_frames = r.U16();
    return r.done();
  }
};

// ---- CRC and COBS ----
inline uint16_t Crc16(const uint8_t* data, size_t n) {
  uint16_t crc = 0xffff;
  for (size_t i = 0; i < n; ++i) {
    crc = static_cast<uint16_t>(crc ^ (static_cast<uint16_t>(data[i]) << 8));
    for (int b = 0; b < 8; ++b) {
      crc = (crc & 0x8000) ? static_cast<uint16_t>((crc << 1) ^ 0x1021)
                           : static_cast<uint16_t>(crc << 1);
    }
  }
  return crc;
}

// Encodes `n` bytes into `out` (room for n + n / 254 + 1); returns the encoded length.
inline size_t CobsEncode(const uint8_t* in, size_t n, uint8_t* out) {
  size_t code_at = 0;
  size_t o = 1;
  uint8_t code = 1;
  for (size_t i = 0; i < n; ++i) {
    if (in[i] == 0) {
      out[code_at] = code;
      code_at = o++;
      code = 1;
    } else {
      out[o++] = in[i];
      if (++code == 0xff) {
        out[code_at] = code;
        code_at = o++;
        code = 1;
      }
    }
  }
  out[code_at] = code;
  return o;
}

// Decodes `n` COBS bytes (no delimiter) into `out` (capacity `cap`); returns the decoded length,
// or 0 when the input is malformed (a zero inside, a code past the end) or does not fit.
inline size_t CobsDecode(const uint8_t* in, size_t n, uint8_t* out, size_t cap) {
  size_t i = 0;
  size_t o = 0;
  while (i < n) {
    const uint8_t code = in[i++];
    if (code == 0 || i + code - 1 > n) return 0;
    for (uint8_t k = 1; k < code; ++k) {
      if (in[i] == 0 || o >= cap) return 0;
      out[o++] = in[i++];
    }
    if (code != 0xff && i < n) {
      if (o >= cap) return 0;
      out[o++] = 0;
    }
  }
  return o;
}

// Builds a whole frame (with its 0x00 delimiter) for message `m` into `out` (kMaxFrame bytes).
// Returns the frame length, 0 if the message does not fit.
template <class Message>
size_t EncodeFrame(const Message& m, uint16_t seq, uint8_t* out) {
  uint8_t payload[kMaxPayload + kCrcSize];
  Writer w(payload, kMaxPayload);
  w.U8(kProtocolVersion);
  w.U8(Message::kType);
  w.U16(seq);
  m.Encode(w);
  if (!w.ok()) return 0;
  size_t n = w.size();
  const uint16_t crc = Crc16(payload, n);
  payload[n++] = static_cast<uint8_t>(crc & 0xff);
  payload[n++] = static_cast<uint8_t>(crc >> 8);
  const size_t len = CobsEncode(payload, n, out);
  out[len] = 0;
  return len + 1;
}

enum FrameError : uint8_t {
  kFrameOk = 0,
  kFrameBadCobs,
  kFrameTooShort,
  kFrameBadCrc,
  kFrameBadVersion,
};

struct FrameView {
  uint8_t type;
  uint16_t seq;
  const uint8_t* body;
  size_t body_size;
};

// Checks one received frame (the bytes between two 0x00, delimiter excluded), decoding into
// `scratch` (kMaxPayload + kCrcSize bytes); on kFrameOk `view` points into `scratch`.
inline FrameError DecodeFrame(const uint8_t* cobs, size_t n, uint8_t* scratch, FrameView* view) {
  const size_t len = CobsDecode(cobs, n, scratch, kMaxPayload + kCrcSize);
  if (len == 0) return kFrameBadCobs;
  if (len < kHeaderSize + kCrcSize) return kFrameTooShort;
  const size_t payload = len - kCrcSize;
  const uint16_t crc = static_cast<uint16_t>(scratch[payload] | (scratch[payload + 1] << 8));
  if (Crc16(scratch, payload) != crc) return kFrameBadCrc;
  if (scratch[0] != kProtocolVersion) return kFrameBadVersion;
  view->type = scratch[1];
  view->seq = static_cast<uint16_t>(scratch[2] | (scratch[3] << 8));
  view->body = scratch + kHeaderSize;
  view->body_size = payload - kHeaderSize;
  return kFrameOk;
}

}  // namespace link
}  // namespace autopilot

#endif  // AUTOPILOT_FIRMWARE_LINK_PROTOCOL_H_
