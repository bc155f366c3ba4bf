#include "firmware/core/firmware_core.h"

#include "firmware/board.h"

namespace autopilot {
namespace firmware {

void LoopStats::Record(uint32_t loop_time_us, uint16_t overruns) {
  const uint16_t t =
      loop_time_us > 0xffffu ? static_cast<uint16_t>(0xffff) : static_cast<uint16_t>(loop_time_us);
  if (t > max_us_) max_us_ = t;
  const uint32_t sum = static_cast<uint32_t>(overruns_) + overruns;
  overruns_ = sum > 0xffffu ? static_cast<uint16_t>(0xffff) : static_cast<uint16_t>(sum);
}

uint16_t LoopStats::TakeMaxUs() {
  const uint16_t m = max_us_;
  max_us_ = 0;
  return m;
}

const char* FirmwareOptions::Validate() const {
  if (const char* e = safety.Validate()) return e;
  if (const char* e = link.Validate()) return e;
  if (const char* e = motor.Validate()) return e;
  if (sensor_age_max_us > 5000) return "sensor_age_max_us must be in [0, 5000]";
  return bump.Validate();
}

FirmwareCore::FirmwareCore(const FirmwareOptions& options, const Calibration& calibration,
                           uint8_t reset_cause)
    : safety_(options.safety),
      receiver_(options.link),
      motor_(options.motor),
      bump_(options.bump),
      calibration_(calibration.Validate() == nullptr ? calibration : Calibration()),
      sensor_age_max_us_(options.sensor_age_max_us > 5000 ? 5000 : options.sensor_age_max_us),
      reset_cause_(reset_cause) {
  if (reset_cause & kMcusrWatchdogReset) safety_.RaiseFault(link::kFaultWatchdogReset);
}

void FirmwareCore::OnLinkBytes(const uint8_t* bytes, size_t n, uint32_t now_us) {
  for (size_t i = 0; i < n; ++i) {
    if (receiver_.Feed(bytes[i], now_us)) Handle(receiver_.message(), now_us);
  }
}

void FirmwareCore::OnLinkBytes(const uint8_t* bytes, const uint32_t* times_us, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (receiver_.Feed(bytes[i], times_us[i])) Handle(receiver_.message(), times_us[i]);
  }
}

void FirmwareCore::Handle(const HostMessage& m, uint32_t now_us) {
  switch (m.type) {
    case link::kDriveCommand:
      safety_.OnDriveCommand(m.drive, m.seq, now_us);
      break;
    case link::kClearLatch:
      // Judged at the next tick whose readings postdate the request (see Control): the
      // conditions of the last tick may predate it (the obstacle gone in between).
      pending_clear_ = static_cast<uint8_t>(pending_clear_ | m.clear.faults);
      pending_clear_us_ = now_us;
      break;
    case link::kSetConfig:
      safety_.OnSetConfig(m.config);
      break;
    case link::kSetCalibration: {
      const Calibration c = Calibration::FromMessage(m.calibration);
      if (c.Validate() != nullptr) {
        receiver_.CountRejectedValue();
        break;
      }
      calibration_ = c;
      calibration_changed_ = true;
      break;
    }
    default:
      break;
  }
}

bool FirmwareCore::CheckTimeout(uint32_t now_us) {
  if (!safety_.CheckTimeout(now_us)) return false;
  motor_out_ = motor_.Stop();
  return true;
}

Actuation FirmwareCore::Control(uint32_t now_us, const SensorInputs& in) {
  last_in_ = in;
  bump_pressed_ = bump_.Update(in.bump_raw_pressed);
  ir_mm_[0] = IrMmFromAdc(in.adc[board::kAdcIrLeft]);
  ir_mm_[1] = IrMmFromAdc(in.adc[board::kAdcIrCentre]);
  ir_mm_[2] = IrMmFromAdc(in.adc[board::kAdcIrRight]);
  safety_.Step(now_us, bump_pressed_, ir_mm_);
  if (pending_clear_ != 0 && static_cast<int32_t>(now_us - pending_clear_us_) >=
                                 static_cast<int32_t>(sensor_age_max_us_)) {
    safety_.OnClearLatch(pending_clear_);
    pending_clear_ = 0;
  }
  const link::DriveCommand& c = safety_.command();
  const bool armed = safety_.armed();
  Actuation out;
  motor_out_ = motor_.Update(armed, c.speed_mmps, (c.flags & link::kDriveBrake) != 0);
  out.motor = motor_out_;
  out.servo_goal_ticks =
      armed ? TicksFromSteering(calibration_, c.steering_mrad) : calibration_.centre_ticks;
  return out;
}

uint8_t FirmwareCore::faults() const {
  uint8_t f = safety_.faults();
  if (!last_in_.imu.ok) f = static_cast<uint8_t>(f | link::kFaultImu);
  if (last_in_.servo_fault) f = static_cast<uint8_t>(f | link::kFaultServo);
  return f;
}

size_t FirmwareCore::BuildHello(uint8_t* out) {
  const link::Hello h{link::kProtocolVersion, kFirmwareMajor, kFirmwareMinor, kFirmwarePatch,
                      reset_cause_};
  return link::EncodeFrame(h, tx_seq_++, out);
}

link::Telemetry FirmwareCore::MakeTelemetry(uint32_t now_us) {
  link::Telemetry t;
  t.time_us = now_us;
  t.state = safety_.state();
  t.faults = faults();
  t.last_command_seq = safety_.last_command_seq();
  for (int i = 0; i < 3; ++i) {
    t.accel_raw[i] = last_in_.imu.accel_raw[i];
    t.gyro_raw[i] = last_in_.imu.gyro_raw[i];
    t.mag_raw[i] = last_in_.imu.mag_raw[i];
    t.ir_mm[i] = ir_mm_[i];
  }
  t.bump = bump_pressed_ ? 1 : 0;
  t.battery_main_mv = BatteryMainMv(last_in_.adc[board::kAdcBatteryMain]);
  t.battery_aux_mv = BatteryAuxMv(last_in_.adc[board::kAdcBatteryAux]);
  t.current_ma = CurrentMaFromAdc(last_in_.adc[board::kAdcCurrent]);
  t.board_temp_cdeg = BoardTempCdegFromAdc(last_in_.adc[board::kAdcBoardTemp]);
  t.servo_position_ticks = last_in_.servo.position_ticks;
  t.servo_load = last_in_.servo.load;
  t.servo_temp_c = last_in_.servo.temperature_c;
  t.servo_error = last_in_.servo.error;
  t.motor_duty_permille = motor_out_.duty_permille;
  t.loop_time_max_us = loop_stats_.TakeMaxUs();
  t.loop_overruns = loop_stats_.overruns();
  t.rx_bad_frames = receiver_.counters().Rejected();
  return t;
}

size_t FirmwareCore::BuildTelemetry(uint32_t now_us, uint8_t* out) {
  return link::EncodeFrame(MakeTelemetry(now_us), tx_seq_++, out);
}

bool FirmwareCore::TakeCalibrationChanged() {
  const bool changed = calibration_changed_;
  calibration_changed_ = false;
  return changed;
}

}  // namespace firmware
}  // namespace autopilot
