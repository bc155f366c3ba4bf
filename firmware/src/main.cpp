// The Arduino Mega 2560 firmware: a fixed-rate loop (Timer1, 200 Hz control, 100 Hz telemetry)
// around FirmwareCore. Between ticks it drains the link (each byte with its receive time from
// the UART interrupt), runs the Dynamixel transactions and checks the failsafe timeout; within a
// tick the timeout is checked again after each long step (IMU, Control, telemetry), so a stop is
// never later than one of those steps (Control, the longest, ~1.6 ms in simavr) after the timeout.
// Reset: motor off until the host arms; MCUSR goes into Hello.reset_cause; the watchdog (120 ms)
// resets a hung loop.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>

#include "firmware/board.h"
#include "firmware/core/firmware_core.h"
#include "firmware/src/hal.h"

namespace fw = autopilot::firmware;
namespace hal = autopilot::firmware::hal;
namespace board = autopilot::board;
namespace link = autopilot::link;

namespace {

constexpr uint16_t kImuRetryTicks = board::kControlHz;  // 1 s between re-inits of a failed IMU
constexpr uint8_t kTicksPerTelemetry = board::kControlHz / board::kTelemetryHz;

bool ImuInit() {
  namespace mpu = fw::mpu;
  uint8_t who = 0;
  if (!hal::TwiReadRegs(board::kMpuAddress, mpu::kWhoAmI, &who, 1) || who != mpu::kWhoAmIValue) {
    return false;
  }
  const uint8_t writes[][2] = {
      {mpu::kPwrMgmt1, mpu::kPwrMgmt1ClockPll},
      {mpu::kSmplrtDiv, mpu::kSampleDiv200Hz},
      {mpu::kConfig, mpu::kDlpf41Hz},
      {mpu::kGyroConfig, mpu::kGyro500Dps},
      {mpu::kAccelConfig, mpu::kAccel4G},
      {mpu::kAccelConfig2, mpu::kDlpf41Hz},
      {mpu::kUserCtrl, 0},
      {mpu::kIntPinCfg, mpu::kBypassEnable},
  };
  for (const auto& w : writes) {
    if (!hal::TwiWriteReg(board::kMpuAddress, w[0], w[1])) return false;
  }
  uint8_t wia = 0;
  if (!hal::TwiReadRegs(board::kAk8963Address, mpu::kAkWia, &wia, 1) || wia != mpu::kAkWiaValue) {
    return false;
  }
  return hal::TwiWriteReg(board::kAk8963Address, mpu::kAkCntl1, mpu::kAkContinuous2_16Bit);
}

bool ImuRead(fw::ImuReading* imu) {
  uint8_t block[fw::mpu::kBlockSize];
  if (!hal::TwiReadRegs(board::kMpuAddress, fw::mpu::kAccelXoutH, block, sizeof(block))) {
    return false;
  }
  fw::ParseMpuBlock(block, imu->accel_raw, imu->gyro_raw);
  uint8_t mag[fw::mpu::kAkBlockSize];
  if (!hal::TwiReadRegs(board::kAk8963Address, fw::mpu::kAkSt1, mag, sizeof(mag))) return false;
  imu->mag_fresh = fw::ParseAk8963Block(mag, imu->mag_raw);
  return true;
}

// The failsafe timeout alone, at the clock now: motor off at once when it trips.
void PollFailsafe(fw::FirmwareCore* core) {
  if (core->CheckTimeout(hal::Micros())) hal::MotorApply(fw::MotorOutput());
}

fw::FirmwareOptions MakeOptions() {
  fw::FirmwareOptions o;
  return o;
}

fw::ServoBusOptions MakeServoOptions() {
  fw::ServoBusOptions o;
  o.id = board::kDynamixelId;
  return o;
}

fw::Calibration LoadCalibration() {
  uint8_t record[fw::kEepromRecordSize];
  hal::EepromRead(fw::kEepromCalibrationAddress, record, sizeof(record));
  fw::Calibration c;
  fw::DecodeEepromRecord(record, &c);  // defaults when blank or corrupt
  return c;
}

}  // namespace

int main() {
  // First: keep the reset cause and stop a watchdog that survived the reset (it stays on, at
  // 15 ms, after a watchdog reset).
  const uint8_t reset_cause = MCUSR;
  MCUSR = 0;
  wdt_disable();

  hal::MotorInit();  // motor off before anything else
  static fw::FirmwareCore core(MakeOptions(), LoadCalibration(), reset_cause);
  static fw::ServoBus servo(MakeServoOptions());
  servo.RequestSetup(core.calibration());

  hal::ClockInit();
  hal::LinkUartInit();
  hal::DxlUartInit();
  hal::AdcInit();
  hal::BumpInit();
  hal::TwiInit();
  sei();
  wdt_enable(WDTO_120MS);

  static uint8_t frame[link::kMaxFrame];
  hal::LinkWrite(frame, core.BuildHello(frame));

  static fw::SensorInputs in;
  in.imu.ok = ImuInit();
  uint16_t imu_retry = 0;
  uint32_t handled_ticks = hal::Ticks();
  uint8_t telemetry_phase = 0;
  uint8_t rx[16];
  uint32_t rx_us[sizeof(rx)];
  uint8_t dxl_tx[fw::dxl::kMaxPacket];

  for (;;) {
    wdt_reset();
    const size_t n = hal::LinkRead(rx, rx_us, sizeof(rx));
    if (n > 0) core.OnLinkBytes(rx, rx_us, n);
    // The clock after the read: no byte handled here is later than `now_us`.
    const uint32_t now_us = hal::Micros();
    if (core.CheckTimeout(now_us)) hal::MotorApply(fw::MotorOutput());

    uint8_t b;
    while (hal::DxlRead(&b)) servo.OnRxByte(b);
    servo.Poll(now_us);
    if (hal::DxlIdle()) {
      const size_t m = servo.TakeTx(dxl_tx, sizeof(dxl_tx), hal::Micros());
      if (m > 0) hal::DxlSend(dxl_tx, m);
    }

    const uint32_t ticks = hal::Ticks();
    if (ticks == handled_ticks) continue;
    // Ticks that passed unhandled are overruns of the loop before.
    const uint32_t missed = ticks - handled_ticks - 1;
    handled_ticks = ticks;
    const uint32_t t0_us = hal::Micros();

    hal::AdcRead(in.adc, fw::kAdcChannels);
    in.bump_raw_pressed = hal::BumpRawPressed();
    if (in.imu.ok) {
      in.imu.ok = ImuRead(&in.imu);
      imu_retry = 0;
    } else if (++imu_retry >= kImuRetryTicks) {
      imu_retry = 0;
      in.imu.ok = ImuInit() && ImuRead(&in.imu);
    }
    PollFailsafe(&core);  // after each long step: TWI here, then Control, then the telemetry
    in.servo = servo.readback();
    in.servo_fault = servo.fault();

    const fw::Actuation a = core.Control(t0_us, in);
    hal::MotorApply(a.motor);
    PollFailsafe(&core);  // Control judged the timeout at t0_us, ~1.6 ms ago at worst
    servo.StartCycle(a.servo_goal_ticks, t0_us);

    if (core.TakeCalibrationChanged()) {
      uint8_t record[fw::kEepromRecordSize];
      fw::EncodeEepromRecord(core.calibration(), record);
      hal::EepromQueueWrite(fw::kEepromCalibrationAddress, record, sizeof(record));
      servo.RequestSetup(core.calibration());
    }
    hal::EepromService();

    if (++telemetry_phase >= kTicksPerTelemetry) {
      telemetry_phase = 0;
      hal::LinkWrite(frame, core.BuildTelemetry(hal::Micros(), frame));
    }
    PollFailsafe(&core);

    const uint32_t loop_us = hal::Micros() - t0_us;
    const bool late = hal::Ticks() != handled_ticks;
    const uint32_t overruns = missed + (late ? 1u : 0u);
    core.loop_stats().Record(loop_us,
                             overruns > 0xffffu ? 0xffffu : static_cast<uint16_t>(overruns));
  }
}
