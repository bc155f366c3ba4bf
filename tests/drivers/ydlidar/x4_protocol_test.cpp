// The spec's test vectors and the command / reply codecs.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "autopilot/drivers/ydlidar_x4.hpp"

namespace autopilot::drivers {
namespace {

using Bytes = std::vector<std::uint8_t>;

// Spec, test vectors: the zero packet.
const Bytes kZeroPacket = {0xAA, 0x55, 0x01, 0x01, 0x53, 0xAE, 0x53, 0xAE, 0xAB, 0x54, 0x00, 0x00};

TEST(X4Protocol, CheckCodeOfTheSpecZeroPacket) {
  EXPECT_EQ(X4CheckCode(kZeroPacket), 0x54AB);
  // The spec's own expansion: 0x55AA ^ 0xAE53 ^ 0x0000 ^ 0x0101 ^ 0xAE53.
  EXPECT_EQ(0x55AA ^ 0xAE53 ^ 0x0000 ^ 0x0101 ^ 0xAE53, 0x54AB);
  Bytes flipped = kZeroPacket;
  flipped[10] ^= 0x01;
  EXPECT_NE(X4CheckCode(flipped), 0x54AB);
  // CS is not part of its own code.
  Bytes other_cs = kZeroPacket;
  other_cs[8] = 0x00;
  EXPECT_EQ(X4CheckCode(other_cs), 0x54AB);
}

TEST(X4Protocol, AngleVectors) {
  // Bytes 4-8 "28 E5 6F BD 79": FSA = 0x6FE5 -> 223.78 deg, LSA = 0x79BD -> 243.47, diff 19.69.
  const double fsa = X4DecodeAngleDeg(0x6FE5);
  const double lsa = X4DecodeAngleDeg(0x79BD);
  EXPECT_NEAR(fsa, 223.78, 0.005);
  EXPECT_NEAR(lsa, 243.47, 0.005);
  EXPECT_NEAR(lsa - fsa, 19.69, 0.005);
  EXPECT_DOUBLE_EQ(fsa, 14322.0 / 64.0);
  EXPECT_EQ(X4EncodeAngle(fsa), 0x6FE5);
  EXPECT_EQ(X4EncodeAngle(lsa), 0x79BD);
  EXPECT_EQ(X4EncodeAngle(X4DecodeAngleDeg(0xAE53)), 0xAE53);
  EXPECT_NEAR(X4DecodeAngleDeg(0xAE53), 348.64, 0.005);
  EXPECT_EQ(X4EncodeAngle(-1.0), 0x0001);  // clamped, check bit set
  EXPECT_EQ(X4EncodeAngle(1e9), 0xFFFF);
  EXPECT_EQ(X4EncodeAngle(NAN), 0x0001);
}

TEST(X4Protocol, DistanceVector) {
  EXPECT_DOUBLE_EQ(X4DistanceMm(0x6FE5), 7161.25);
  EXPECT_EQ(X4EncodeDistance(7161.25), 0x6FE5);
  EXPECT_EQ(X4EncodeDistance(7161.3), 0x6FE5);  // nearest quarter millimetre
  EXPECT_EQ(X4EncodeDistance(-5.0), 0);
  EXPECT_EQ(X4EncodeDistance(1e9), 0xFFFF);
  EXPECT_DOUBLE_EQ(X4DistanceMm(0), 0.0);
}

TEST(X4Protocol, AngleCorrectionVectors) {
  EXPECT_NEAR(X4AngleCorrectionDeg(1000.0), -6.7622, 5e-4);
  EXPECT_NEAR(X4AngleCorrectionDeg(8000.0), -7.8374, 5e-4);
  EXPECT_DOUBLE_EQ(X4AngleCorrectionDeg(0.0), 0.0);  // no return: no correction
  EXPECT_NEAR(X4AngleCorrectionDeg(155.3), 0.0, 1e-12);
  EXPECT_GT(X4AngleCorrectionDeg(120.0), 0.0);  // closer than 155.3 mm the sign flips
}

TEST(X4Protocol, WrapDegrees) {
  EXPECT_DOUBLE_EQ(WrapX4Degrees(360.0), 0.0);
  EXPECT_DOUBLE_EQ(WrapX4Degrees(-6.75), 353.25);
  EXPECT_DOUBLE_EQ(WrapX4Degrees(725.5), 5.5);
  EXPECT_LT(WrapX4Degrees(-1e-17), 360.0);
}

TEST(X4Protocol, Commands) {
  EXPECT_EQ(EncodeX4Command(X4Command::kStartScan), (std::array<std::uint8_t, 2>{0xA5, 0x60}));
  EXPECT_EQ(EncodeX4Command(X4Command::kStop), (std::array<std::uint8_t, 2>{0xA5, 0x65}));
  EXPECT_EQ(EncodeX4Command(X4Command::kDeviceInfo), (std::array<std::uint8_t, 2>{0xA5, 0x90}));
  EXPECT_EQ(EncodeX4Command(X4Command::kHealth), (std::array<std::uint8_t, 2>{0xA5, 0x91}));
  EXPECT_EQ(EncodeX4Command(X4Command::kRestart), (std::array<std::uint8_t, 2>{0xA5, 0x80}));
}

TEST(X4Protocol, ReplyHeadersMatchTheSpec) {
  using H = std::array<std::uint8_t, kX4ReplyHeaderBytes>;
  EXPECT_EQ(EncodeX4ReplyHeader(X4ScanReplyHeader()),
            (H{0xA5, 0x5A, 0x05, 0x00, 0x00, 0x40, 0x81}));
  EXPECT_EQ(EncodeX4ReplyHeader(X4DeviceInfoReplyHeader()),
            (H{0xA5, 0x5A, 0x14, 0x00, 0x00, 0x00, 0x04}));
  EXPECT_EQ(EncodeX4ReplyHeader(X4HealthReplyHeader()),
            (H{0xA5, 0x5A, 0x03, 0x00, 0x00, 0x00, 0x06}));

  const H scan = {0xA5, 0x5A, 0x05, 0x00, 0x00, 0x40, 0x81};
  const auto decoded = DecodeX4ReplyHeader(scan);
  ASSERT_TRUE(decoded.has_value());
  EXPECT_EQ(decoded->length_bytes, 5u);
  EXPECT_EQ(decoded->mode, 1);
  EXPECT_EQ(decoded->type, 0x81);
  EXPECT_EQ(X4KnownReplyPayloadBytes(*decoded), std::optional<std::size_t>(0));
  EXPECT_EQ(X4KnownReplyPayloadBytes(X4DeviceInfoReplyHeader()), std::optional<std::size_t>(20));
  EXPECT_EQ(X4KnownReplyPayloadBytes(X4HealthReplyHeader()), std::optional<std::size_t>(3));
  EXPECT_FALSE(X4KnownReplyPayloadBytes({3, 0, 0x99}).has_value());
  EXPECT_FALSE(X4KnownReplyPayloadBytes({1000, 0, 0x04}).has_value());

  EXPECT_FALSE(DecodeX4ReplyHeader(std::span(scan).first(6)).has_value());
  H bad = scan;
  bad[1] = 0x5B;
  EXPECT_FALSE(DecodeX4ReplyHeader(bad).has_value());
}

TEST(X4Protocol, DeviceInfoAndHealthPayloads) {
  X4DeviceInfo info;
  info.model = 6;
  info.firmware_major = 1;
  info.firmware_minor = 5;
  info.hardware = 2;
  info.serial = {2, 0, 1, 8, 0, 5, 1, 4, 0, 0, 0, 0, 0, 0, 0, 0xC};
  const auto bytes = EncodeX4DeviceInfo(info);
  EXPECT_EQ(bytes[0], 6);
  EXPECT_EQ(bytes[1], 1);  // firmware low byte = major
  EXPECT_EQ(bytes[2], 5);
  EXPECT_EQ(bytes[3], 2);
  EXPECT_EQ(bytes[19], 0xC);
  EXPECT_EQ(DecodeX4DeviceInfo(bytes), info);
  EXPECT_EQ(info.SerialString(), "201805140000000C");
  EXPECT_FALSE(DecodeX4DeviceInfo(std::span(bytes).first(19)).has_value());

  const std::array<std::uint8_t, 3> health_bytes = {0x02, 0x34, 0x12};
  const auto health = DecodeX4Health(health_bytes);
  ASSERT_TRUE(health.has_value());
  EXPECT_EQ(health->status, X4Health::kError);
  EXPECT_EQ(health->error_code, 0x1234);
  EXPECT_EQ(EncodeX4Health(*health), health_bytes);
  EXPECT_FALSE(DecodeX4Health(std::span(health_bytes).first(2)).has_value());
}

}  // namespace
}  // namespace autopilot::drivers
