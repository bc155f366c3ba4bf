// YDLIDAR X4 commands, reply headers and payloads, and the packet field codecs
// (shared/specs/ydlidar-x4-protocol.md).

#include <cmath>
#include <cstdio>

#include "autopilot/drivers/ydlidar_x4.hpp"

namespace autopilot::drivers {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::uint8_t kReplySync1 = 0xA5;
constexpr std::uint8_t kReplySync2 = 0x5A;

std::uint16_t Le16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }

}  // namespace

std::array<std::uint8_t, 2> EncodeX4Command(X4Command command) {
  return {kX4CommandSync, static_cast<std::uint8_t>(command)};
}

X4ReplyHeader X4ScanReplyHeader() { return {5, 1, static_cast<std::uint8_t>(X4ReplyType::kScan)}; }
X4ReplyHeader X4DeviceInfoReplyHeader() {
  return {static_cast<std::uint32_t>(kX4DeviceInfoBytes), 0,
          static_cast<std::uint8_t>(X4ReplyType::kDeviceInfo)};
}
X4ReplyHeader X4HealthReplyHeader() {
  return {static_cast<std::uint32_t>(kX4HealthBytes), 0,
          static_cast<std::uint8_t>(X4ReplyType::kHealth)};
}

std::array<std::uint8_t, kX4ReplyHeaderBytes> EncodeX4ReplyHeader(const X4ReplyHeader& header) {
  const std::uint32_t word =
      (header.length_bytes & 0x3FFFFFFFu) | (static_cast<std::uint32_t>(header.mode & 0x3u) << 30);
  return {kReplySync1,
          kReplySync2,
          static_cast<std::uint8_t>(word & 0xFFu),
          static_cast<std::uint8_t>((word >> 8) & 0xFFu),
          static_cast<std::uint8_t>((word >> 16) & 0xFFu),
          static_cast<std::uint8_t>((word >> 24) & 0xFFu),
          header.type};
}

std::optional<X4ReplyHeader> DecodeX4ReplyHeader(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < kX4ReplyHeaderBytes || bytes[0] != kReplySync1 || bytes[1] != kReplySync2) {
    return std::nullopt;
  }
  const std::uint32_t word =
      static_cast<std::uint32_t>(bytes[2]) | (static_cast<std::uint32_t>(bytes[3]) << 8) |
      (static_cast<std::uint32_t>(bytes[4]) << 16) | (static_cast<std::uint32_t>(bytes[5]) << 24);
  X4ReplyHeader header;
  header.length_bytes = word & 0x3FFFFFFFu;
  header.mode = static_cast<std::uint8_t>(word >> 30);
  header.type = bytes[6];
  return header;
}

std::optional<std::size_t> X4KnownReplyPayloadBytes(const X4ReplyHeader& header) {
  // Only the three headers the X4 sends: random bytes matching one of them by chance is unlikely,
  // and none can then hold back a good packet for long.
  if (header.type == static_cast<std::uint8_t>(X4ReplyType::kScan) && header.mode == 1) return 0;
  if (header.type == static_cast<std::uint8_t>(X4ReplyType::kDeviceInfo) && header.mode == 0 &&
      header.length_bytes == kX4DeviceInfoBytes) {
    return kX4DeviceInfoBytes;
  }
  if (header.type == static_cast<std::uint8_t>(X4ReplyType::kHealth) && header.mode == 0 &&
      header.length_bytes == kX4HealthBytes) {
    return kX4HealthBytes;
  }
  return std::nullopt;
}

std::string X4DeviceInfo::SerialString() const {
  std::string out;
  char digit[4];
  for (const std::uint8_t b : serial) {
    std::snprintf(digit, sizeof(digit), "%X", static_cast<unsigned>(b));
    out += digit;
  }
  return out;
}

std::array<std::uint8_t, kX4DeviceInfoBytes> EncodeX4DeviceInfo(const X4DeviceInfo& info) {
  std::array<std::uint8_t, kX4DeviceInfoBytes> out{};
  out[0] = info.model;
  out[1] = info.firmware_major;  // firmware word, low byte = major (spec [S4])
  out[2] = info.firmware_minor;
  out[3] = info.hardware;
  for (std::size_t i = 0; i < info.serial.size(); ++i) out[4 + i] = info.serial[i];
  return out;
}

std::optional<X4DeviceInfo> DecodeX4DeviceInfo(std::span<const std::uint8_t> payload) {
  if (payload.size() < kX4DeviceInfoBytes) return std::nullopt;
  X4DeviceInfo info;
  info.model = payload[0];
  info.firmware_major = payload[1];
  info.firmware_minor = payload[2];
  info.hardware = payload[3];
  for (std::size_t i = 0; i < info.serial.size(); ++i) info.serial[i] = payload[4 + i];
  return info;
}

std::array<std::uint8_t, kX4HealthBytes> EncodeX4Health(const X4Health& health) {
  return {health.status, static_cast<std::uint8_t>(health.error_code & 0xFFu),
          static_cast<std::uint8_t>(health.error_code >> 8)};
}

std::optional<X4Health> DecodeX4Health(std::span<const std::uint8_t> payload) {
  if (payload.size() < kX4HealthBytes) return std::nullopt;
  X4Health health;
  health.status = payload[0];
  health.error_code = Le16(&payload[1]);
  return health;
}

std::uint16_t X4CheckCode(std::span<const std::uint8_t> packet) {
  std::uint16_t cs = 0;
  const std::size_t n = packet.size();
  for (std::size_t i = 0; i + 1 < n; i += 2) {
    if (i == 8) continue;  // CS itself
    cs = static_cast<std::uint16_t>(cs ^ Le16(&packet[i]));
  }
  return cs;
}

double X4DecodeAngleDeg(std::uint16_t encoded) { return static_cast<double>(encoded >> 1) / 64.0; }

std::uint16_t X4EncodeAngle(double angle_deg) {
  double q = std::isfinite(angle_deg) ? std::round(angle_deg * 64.0) : 0.0;
  if (q < 0.0) q = 0.0;
  if (q > 32767.0) q = 32767.0;
  return static_cast<std::uint16_t>((static_cast<unsigned>(q) << 1) | 1u);
}

double X4DistanceMm(std::uint16_t sample) { return static_cast<double>(sample) / 4.0; }

std::uint16_t X4EncodeDistance(double distance_mm) {
  double q = std::isfinite(distance_mm) ? std::round(distance_mm * 4.0) : 0.0;
  if (q < 0.0) q = 0.0;
  if (q > 65535.0) q = 65535.0;
  return static_cast<std::uint16_t>(q);
}

double X4AngleCorrectionDeg(double distance_mm) {
  if (!(distance_mm > 0.0)) return 0.0;
  // Spec "second-level decode": the triangulation offset of the X4's laser and lens.
  return std::atan(21.8 * (155.3 - distance_mm) / (155.3 * distance_mm)) * 180.0 / kPi;
}

double WrapX4Degrees(double angle_deg) {
  if (!std::isfinite(angle_deg)) return 0.0;
  double a = std::fmod(angle_deg, 360.0);
  if (a < 0.0) a += 360.0;
  if (a >= 360.0) a -= 360.0;  // fmod of a tiny negative value rounds up to 360
  return a;
}

}  // namespace autopilot::drivers
