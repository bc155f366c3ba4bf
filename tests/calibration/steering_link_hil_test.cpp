// The steering calibration written to the real Mega firmware ELF in simavr: the fitted servo map
// goes out as the tool's SetCalibration frame; the firmware must take it (no new rejected frame
// in its telemetry), set the MX-28's angle limits from it, store it in its EEPROM record and
// steer by it; a calibration the firmware must refuse is caught by the tool's check.
// Skips when the ELF was not built (no avr-gcc).
#include <avr_eeprom.h>
#include <gtest/gtest.h>
#include <sim_avr.h>

#include <filesystem>
#include <memory>
#include <vector>

#include "autopilot/calibration/tools.hpp"
#include "autopilot/drivers/link.hpp"
#include "firmware/core/steering.h"
#include "simavr_harness.h"

namespace autopilot::calibration {
namespace {

class SteeringLinkHil : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string elf = AUTOPILOT_FIRMWARE_ELF_PATH;
    if (elf.empty() || !std::filesystem::exists(elf)) {
      GTEST_SKIP() << "firmware ELF not built (avr-gcc missing?): '" << elf << "'";
    }
    hil::HarnessOptions options;
    options.firmware_elf = elf;
    auto h = hil::SimavrHarness::Create(options);
    ASSERT_TRUE(h.ok()) << h.status().ToString();
    sim_ = std::move(h).value();
  }
  // Runs and returns the last telemetry's rx_bad_frames.
  std::uint16_t RunAndReadBadFrames(core::DurationUs duration_us) {
    EXPECT_TRUE(sim_->RunFor(duration_us).ok());
    std::vector<drivers::LinkMessage> out;
    for (const hil::TimedByte& b : sim_->TakeFromFirmware()) {
      decoder_.Feed(std::span<const std::uint8_t>(&b.byte, 1), b.time_us, &out);
    }
    for (const auto& m : out) {
      if (const auto* t = std::get_if<link::Telemetry>(&m.payload)) last_bad_ = t->rx_bad_frames;
    }
    return last_bad_;
  }
  std::unique_ptr<hil::SimavrHarness> sim_;
  drivers::LinkDecoder decoder_;
  std::uint16_t last_bad_ = 0xffff;
};

TEST_F(SteeringLinkHil, FirmwareTakesAndStoresTheFittedCalibration) {
  SteeringCorrection c;  // a fit like the one of the synthetic manoeuvre
  c.servo_centre_ticks = 2071;
  c.servo_left_ticks = 2371;
  c.servo_right_ticks = 1771;
  c.steering_left_mrad = 395;
  c.steering_right_mrad = -430;
  const std::uint16_t before = RunAndReadBadFrames(500000);
  ASSERT_NE(before, 0xffff) << "no telemetry";
  sim_->SendToFirmware(drivers::EncodeLinkFrame(SteeringCalibrationMessage(c), 1));
  const std::uint16_t after = RunAndReadBadFrames(300000);
  EXPECT_TRUE(CheckCalibrationAccepted(before, after).ok());

  // The MX-28's CW/CCW limits follow the calibration.
  EXPECT_EQ(sim_->servo().ReadWord(hil::mx28::kCwAngleLimit), 1771);
  EXPECT_EQ(sim_->servo().ReadWord(hil::mx28::kCcwAngleLimit), 2371);
  // The EEPROM record decodes to it.
  std::uint8_t record[firmware::kEepromRecordSize] = {};
  avr_eeprom_desc_t desc;
  desc.ee = record;
  desc.offset = firmware::kEepromCalibrationAddress;
  desc.size = firmware::kEepromRecordSize;
  // simavr 1.6's EEPROM_GET copies the bytes but returns -1 (its handler never sets success);
  // the record's own magic and CRC below tell whether anything was copied.
  avr_ioctl(sim_->avr(), AVR_IOCTL_EEPROM_GET, &desc);
  firmware::Calibration stored;
  ASSERT_EQ(firmware::DecodeEepromRecord(desc.ee, &stored), firmware::kEepromOk);
  EXPECT_EQ(stored.centre_ticks, 2071);
  EXPECT_EQ(stored.left_ticks, 2371);
  EXPECT_EQ(stored.right_ticks, 1771);
  EXPECT_EQ(stored.left_mrad, 395);
  EXPECT_EQ(stored.right_mrad, -430);

  // And the firmware steers by it: half the right limit -> half the way to the right ticks.
  for (int i = 0; i < 20; ++i) {
    sim_->SendToFirmware(drivers::EncodeLinkFrame(link::DriveCommand{0, -215, link::kDriveArm},
                                                  static_cast<std::uint16_t>(2 + i)));
    RunAndReadBadFrames(20000);
  }
  EXPECT_NEAR(sim_->servo().goal_position_ticks(), 2071 - 150, 1);
}

TEST_F(SteeringLinkHil, RefusedCalibrationIsReported) {
  SteeringCorrection c;
  c.servo_centre_ticks = 2071;
  c.servo_left_ticks = 2371;
  c.servo_right_ticks = 2200;  // on the same side of centre as left: the firmware refuses it
  const std::uint16_t before = RunAndReadBadFrames(500000);
  sim_->SendToFirmware(drivers::EncodeLinkFrame(SteeringCalibrationMessage(c), 1));
  const std::uint16_t after = RunAndReadBadFrames(300000);
  const core::Status s = CheckCalibrationAccepted(before, after);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("rejected"), std::string::npos);
  // The defaults stay: limits 1748..2348.
  EXPECT_EQ(sim_->servo().ReadWord(hil::mx28::kCwAngleLimit), 1748);
}

}  // namespace
}  // namespace autopilot::calibration
