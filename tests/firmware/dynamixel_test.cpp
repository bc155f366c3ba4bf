#include "firmware/core/dynamixel.h"

#include <gtest/gtest.h>

#include <vector>

namespace autopilot::firmware {
namespace {

std::vector<uint8_t> Bytes(const uint8_t* p, size_t n) { return std::vector<uint8_t>(p, p + n); }

TEST(Dynamixel, InstructionPacketsMatchTheProtocolManual) {
  uint8_t out[dxl::kMaxPacket];
  // Robotis Protocol 1.0 e-manual examples: PING id 1, READ id 1 address 43 length 1.
  EXPECT_EQ(Bytes(out, dxl::BuildPing(1, out, sizeof(out))),
            (std::vector<uint8_t>{0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB}));
  EXPECT_EQ(Bytes(out, dxl::BuildRead(1, 43, 1, out, sizeof(out))),
            (std::vector<uint8_t>{0xFF, 0xFF, 0x01, 0x04, 0x02, 0x2B, 0x01, 0xCC}));
  // WRITE id 1 goal position (30) = 0x0200.
  EXPECT_EQ(Bytes(out, dxl::BuildWrite16(1, dxl::kAddrGoalPosition, 0x0200, out, sizeof(out))),
            (std::vector<uint8_t>{0xFF, 0xFF, 0x01, 0x05, 0x03, 0x1E, 0x00, 0x02, 0xD6}));
  EXPECT_EQ(dxl::BuildPing(1, out, 5), 0u);  // does not fit
}

TEST(Dynamixel, ParsesStatusPacketsAndRejectsCorruptOnes) {
  dxl::PacketParser p;
  const uint8_t good[] = {0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDB};  // READ answer, value 32
  int done = 0;
  for (uint8_t b : good) done += p.Feed(b) ? 1 : 0;
  ASSERT_EQ(done, 1);
  EXPECT_EQ(p.packet().id, 1);
  EXPECT_EQ(p.packet().code, 0);
  ASSERT_EQ(p.packet().n_params, 1);
  EXPECT_EQ(p.packet().params[0], 0x20);

  // Every single-bit error in id/length/error/params/checksum is caught or resynchronised.
  for (size_t i = 2; i < sizeof(good); ++i) {
    dxl::PacketParser q;
    uint8_t bad[sizeof(good)];
    std::copy(good, good + sizeof(good), bad);
    bad[i] ^= 0x04;
    int n = 0;
    for (uint8_t b : bad) n += q.Feed(b) ? 1 : 0;
    EXPECT_EQ(n, 0) << "byte " << i;
  }
  // Noise and a truncated packet before a good one: the good one still parses.
  dxl::PacketParser r;
  const std::vector<uint8_t> stream = {0x13, 0xFF, 0x00, 0xFF, 0xFF, 0x01, 0x40,  // bad length
                                       0xFF, 0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDB};
  done = 0;
  for (uint8_t b : stream) done += r.Feed(b) ? 1 : 0;
  EXPECT_EQ(done, 1);
  EXPECT_EQ(r.counters().bad_length, 1);
}

TEST(Dynamixel, LoadSign) {
  EXPECT_EQ(dxl::LoadFromRaw(100), 100);    // CCW
  EXPECT_EQ(dxl::LoadFromRaw(1124), -100);  // CW: bit 10
  EXPECT_EQ(dxl::LoadFromRaw(0xffff), -1023);
}

// A minimal MX-28 answering the bus: position 2100, load CW 50, temperature 41.
size_t Answer(const uint8_t* instruction, size_t n, uint8_t error, uint8_t* out) {
  dxl::PacketParser p;
  bool got = false;
  for (size_t i = 0; i < n; ++i) got = p.Feed(instruction[i]) || got;
  if (!got) return 0;
  if (p.packet().code == dxl::kReadData) {
    const uint8_t state[8] = {0x34, 0x08, 0, 0, 0x32, 0x04, 120, 41};
    return dxl::BuildStatus(1, error, state, p.packet().params[1], out, dxl::kMaxPacket);
  }
  return dxl::BuildStatus(1, error, nullptr, 0, out, dxl::kMaxPacket);
}

TEST(ServoBus, SetupThenGoalAndReadEachCycle) {
  ServoBus bus(ServoBusOptions{});
  bus.RequestSetup(Calibration());
  ASSERT_TRUE(bus.StartCycle(2200, 0));
  std::vector<std::vector<uint8_t>> sent;
  uint8_t tx[dxl::kMaxPacket];
  uint8_t rx[dxl::kMaxPacket];
  uint32_t t = 0;
  while (bus.busy()) {
    const size_t n = bus.TakeTx(tx, sizeof(tx), t);
    ASSERT_GT(n, 0u);
    sent.push_back(Bytes(tx, n));
    const size_t m = Answer(tx, n, 0, rx);
    for (size_t i = 0; i < m; ++i) bus.OnRxByte(rx[i]);
    t += 300;
  }
  ASSERT_EQ(sent.size(), 5u);
  // Angle limits 6..9 = 1748, 2348; moving speed; torque on; goal 2200; read 36..43.
  EXPECT_EQ(sent[0], (std::vector<uint8_t>{
                         0xFF, 0xFF, 1, 7, 3, 6, 0xD4, 0x06, 0x2C, 0x09,
                         static_cast<uint8_t>(~(1 + 7 + 3 + 6 + 0xD4 + 0x06 + 0x2C + 0x09))}));
  EXPECT_EQ(sent[1][5], dxl::kAddrMovingSpeed);
  EXPECT_EQ(sent[2][5], dxl::kAddrTorqueEnable);
  EXPECT_EQ(sent[2][6], 1);
  EXPECT_EQ(sent[3][5], dxl::kAddrGoalPosition);
  EXPECT_EQ(sent[3][6] | (sent[3][7] << 8), 2200);
  EXPECT_EQ(sent[4][4], dxl::kReadData);
  EXPECT_EQ(sent[4][5], 36);
  EXPECT_EQ(sent[4][6], 8);
  EXPECT_TRUE(bus.setup_done());
  EXPECT_FALSE(bus.fault());
  EXPECT_EQ(bus.readback().position_ticks, 2100);
  EXPECT_EQ(bus.readback().load, -50);
  EXPECT_EQ(bus.readback().temperature_c, 41);
  // The next cycle is just goal + read.
  ASSERT_TRUE(bus.StartCycle(2000, 5000));
  int packets = 0;
  while (bus.busy()) {
    const size_t n = bus.TakeTx(tx, sizeof(tx), 5000);
    const size_t m = Answer(tx, n, dxl::kErrorOverheating, rx);
    for (size_t i = 0; i < m; ++i) bus.OnRxByte(rx[i]);
    ++packets;
  }
  EXPECT_EQ(packets, 2);
  EXPECT_EQ(bus.readback().error, dxl::kErrorOverheating);
  EXPECT_TRUE(bus.fault());
}

TEST(ServoBus, MissingServoTimesOutAndFaults) {
  ServoBusOptions o;
  o.setup_retry_cycles = 1000;
  ServoBus bus(o);
  bus.RequestSetup(Calibration());
  uint8_t tx[dxl::kMaxPacket];
  uint32_t t = 0;
  for (int cycle = 0; cycle < 3; ++cycle) {
    ASSERT_TRUE(bus.StartCycle(2048, t));
    while (bus.busy()) {
      EXPECT_GT(bus.TakeTx(tx, sizeof(tx), t), 0u);
      bus.Poll(t + 1499);
      ASSERT_TRUE(bus.busy());  // not before the timeout
      t += 1500;
      bus.Poll(t);
    }
    t += 5000;
  }
  // Setup is tried once (then every 1000 cycles), goal + read every cycle.
  EXPECT_EQ(bus.counters().timeouts, 3 + 2 * 3);
  EXPECT_TRUE(bus.fault());
  EXPECT_FALSE(bus.setup_done());
}

TEST(ServoBus, CorruptedStatusIsNotAccepted) {
  ServoBus bus(ServoBusOptions{});
  ASSERT_TRUE(bus.StartCycle(2048, 0));
  uint8_t tx[dxl::kMaxPacket];
  uint8_t rx[dxl::kMaxPacket];
  size_t n = bus.TakeTx(tx, sizeof(tx), 0);  // goal write
  size_t m = Answer(tx, n, 0, rx);
  for (size_t i = 0; i < m; ++i) bus.OnRxByte(rx[i]);
  n = bus.TakeTx(tx, sizeof(tx), 100);  // read
  m = Answer(tx, n, 0, rx);
  rx[5] ^= 0x01;  // position low byte: the checksum fails
  for (size_t i = 0; i < m; ++i) bus.OnRxByte(rx[i]);
  EXPECT_TRUE(bus.busy());
  EXPECT_EQ(bus.parser_counters().bad_checksum, 1);
  EXPECT_EQ(bus.readback().position_ticks, 0);
  bus.Poll(100 + 1500);
  EXPECT_FALSE(bus.busy());
  EXPECT_EQ(bus.counters().timeouts, 1);
}

}  // namespace
}  // namespace autopilot::firmware
