#include "firmware/core/link_receiver.h"

#include <gtest/gtest.h>

#include <vector>

namespace autopilot::firmware {
namespace {

std::vector<uint8_t> Frame(const link::DriveCommand& c, uint16_t seq) {
  std::vector<uint8_t> out(link::kMaxFrame);
  out.resize(link::EncodeFrame(c, seq, out.data()));
  return out;
}

// A frame with any header and body, CRC and COBS done right.
std::vector<uint8_t> RawFrame(uint8_t version, uint8_t type, const uint8_t* body, size_t n) {
  uint8_t payload[link::kMaxPayload + link::kCrcSize] = {version, type, 1, 0};
  for (size_t i = 0; i < n; ++i) payload[link::kHeaderSize + i] = body[i];
  size_t size = link::kHeaderSize + n;
  const uint16_t crc = link::Crc16(payload, size);
  payload[size++] = static_cast<uint8_t>(crc & 0xff);
  payload[size++] = static_cast<uint8_t>(crc >> 8);
  uint8_t out[link::kMaxFrame];
  const size_t len = link::CobsEncode(payload, size, out);
  out[len] = 0;
  return std::vector<uint8_t>(out, out + len + 1);
}

// Feeds the bytes; returns how many messages were accepted.
int FeedAll(LinkReceiver* r, const std::vector<uint8_t>& bytes, uint32_t now_us) {
  int accepted = 0;
  for (uint8_t b : bytes) accepted += r->Feed(b, now_us) ? 1 : 0;
  return accepted;
}

TEST(LinkReceiver, AcceptsAFrameAndDecodesIt) {
  LinkReceiver r(LinkReceiverOptions{});
  ASSERT_EQ(FeedAll(&r, Frame({-250, 120, link::kDriveArm}, 7), 0), 1);
  EXPECT_EQ(r.message().type, link::kDriveCommand);
  EXPECT_EQ(r.message().seq, 7);
  EXPECT_EQ(r.message().drive.speed_mmps, -250);
  EXPECT_EQ(r.message().drive.steering_mrad, 120);
  EXPECT_EQ(r.message().drive.flags, link::kDriveArm);
  EXPECT_EQ(r.counters().Rejected(), 0);
}

TEST(LinkReceiver, RejectsReplayedAndOldSeqAndCountsThem) {
  LinkReceiver r(LinkReceiverOptions{});
  EXPECT_EQ(FeedAll(&r, Frame({100, 0, 1}, 10), 0), 1);
  EXPECT_EQ(FeedAll(&r, Frame({100, 0, 1}, 10), 1000), 0);  // replay
  EXPECT_EQ(FeedAll(&r, Frame({100, 0, 1}, 9), 2000), 0);   // old
  EXPECT_EQ(FeedAll(&r, Frame({100, 0, 1}, static_cast<uint16_t>(10 - 0x7fff)), 3000), 0);
  EXPECT_EQ(r.counters().stale_seq, 3);
  EXPECT_EQ(FeedAll(&r, Frame({100, 0, 1}, 12), 4000), 1);  // a gap is fine
  EXPECT_EQ(r.counters().Rejected(), 3);
}

TEST(LinkReceiver, SeqWrapsAround) {
  LinkReceiver r(LinkReceiverOptions{});
  EXPECT_EQ(FeedAll(&r, Frame({1, 0, 1}, 0xfffe), 0), 1);
  EXPECT_EQ(FeedAll(&r, Frame({1, 0, 1}, 0xffff), 10), 1);
  EXPECT_EQ(FeedAll(&r, Frame({1, 0, 1}, 0), 20), 1);
  EXPECT_EQ(FeedAll(&r, Frame({1, 0, 1}, 0xffff), 30), 0);
}

TEST(LinkReceiver, ResyncsAfterSilence) {
  LinkReceiver r(LinkReceiverOptions{});
  EXPECT_EQ(FeedAll(&r, Frame({1, 0, 1}, 5000), 0), 1);
  EXPECT_EQ(FeedAll(&r, Frame({1, 0, 1}, 0), 999'999), 0);  // restarted host, too soon
  EXPECT_EQ(FeedAll(&r, Frame({1, 0, 1}, 1), 1'000'000), 1);
  EXPECT_EQ(FeedAll(&r, Frame({1, 0, 1}, 1), 1'000'010), 0);
}

TEST(LinkReceiver, CountsCorruptedTruncatedAndOversizeFrames) {
  LinkReceiver r(LinkReceiverOptions{});
  std::vector<uint8_t> bad_crc = Frame({100, 0, 1}, 1);
  bad_crc[5] ^= 0x40;  // never turns a byte into 0x00 (COBS code bytes here are small)
  EXPECT_EQ(FeedAll(&r, bad_crc, 0), 0);
  EXPECT_EQ(r.counters().bad_crc, 1);

  const std::vector<uint8_t> whole = Frame({100, 0, 1}, 2);
  const std::vector<uint8_t> truncated = {whole[0], whole[1], whole[2], 0};  // cut short
  EXPECT_EQ(FeedAll(&r, truncated, 0), 0);

  const std::vector<uint8_t> garbage(200, 0x55);
  EXPECT_EQ(FeedAll(&r, garbage, 0), 0);
  EXPECT_EQ(FeedAll(&r, {0}, 0), 0);
  EXPECT_EQ(r.counters().oversize, 1);

  // A valid frame of the wrong body size for its type.
  const uint8_t short_body[3] = {1, 2, 3};
  const std::vector<uint8_t> frame =
      RawFrame(link::kProtocolVersion, link::kDriveCommand, short_body, sizeof(short_body));
  EXPECT_EQ(FeedAll(&r, frame, 0), 0);
  EXPECT_EQ(r.counters().bad_length, 1);
  EXPECT_EQ(r.counters().Rejected(), 4);  // crc, truncated (cobs or short), oversize, length

  // The receiver has resynchronised: the next good frame is accepted.
  EXPECT_EQ(FeedAll(&r, Frame({100, 0, 1}, 3), 0), 1);
}

TEST(LinkReceiver, RejectsOtherVersionAndUnknownType) {
  LinkReceiver r(LinkReceiverOptions{});
  const uint8_t body[1] = {0};
  auto make = [&](uint8_t version, uint8_t type) { return RawFrame(version, type, body, 1); };
  EXPECT_EQ(FeedAll(&r, make(2, link::kClearLatch), 0), 0);
  EXPECT_EQ(FeedAll(&r, make(link::kProtocolVersion, 0x7f), 0), 0);
  EXPECT_EQ(r.counters().bad_version, 1);
  EXPECT_EQ(r.counters().unknown_type, 1);
  EXPECT_EQ(FeedAll(&r, make(link::kProtocolVersion, link::kClearLatch), 0), 1);
}

}  // namespace
}  // namespace autopilot::firmware
