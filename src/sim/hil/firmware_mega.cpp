#include "firmware_mega.h"

#include <cmath>

namespace autopilot::sim {

core::StatusOr<std::unique_ptr<FirmwareMega>> FirmwareMega::Create(const std::string& elf_path,
                                                                   double max_speed_mps,
                                                                   double steering_rad_per_tick) {
  hil::HarnessOptions o;
  o.firmware_elf = elf_path;
  auto harness = hil::SimavrHarness::Create(o);
  if (!harness.ok()) return harness.status();
  return std::unique_ptr<FirmwareMega>(
      new FirmwareMega(std::move(harness).value(), max_speed_mps, steering_rad_per_tick));
}

void FirmwareMega::ReceiveFromHost(std::span<const std::uint8_t> bytes, core::TimeUs now_us) {
  (void)now_us;  // clocked into UART0 from the harness's current time at the baud rate
  harness_->SendToFirmware(bytes);
}

VehicleCommand FirmwareMega::Step(core::TimeUs now_us, const VehicleState& truth,
                                  const MegaSensorInputs& in, std::vector<std::uint8_t>* to_host) {
  for (int i = 0; i < 3; ++i)
    harness_->SetIrRangeM(i, in.ir_range_m[i] < 0 ? 1.5 : in.ir_range_m[i]);
  harness_->SetBumpPressed(in.bump);
  harness_->SetBatteryMainV(in.battery_main_v);
  hil::ImuTruth imu;
  constexpr double kG = 9.80665;
  imu.accel_g[0] = truth.acceleration_mps2 / kG;
  imu.accel_g[1] = truth.speed_mps * truth.yaw_rate_radps / kG;
  imu.accel_g[2] = 1.0;
  imu.gyro_dps[2] = truth.yaw_rate_radps * 180.0 / M_PI;
  // The earth's field (central Europe) in body axes, level.
  const double c = std::cos(truth.yaw_rad);
  const double s = std::sin(truth.yaw_rad);
  imu.mag_ut[0] = c * 0.8 + s * 21.0;
  imu.mag_ut[1] = -s * 0.8 + c * 21.0;
  imu.mag_ut[2] = -43.0;
  harness_->imu().set_truth(imu);

  // A halted or crashed firmware stops answering; the host's failsafe and supervisor see it.
  if (!harness_->halted()) (void)harness_->RunUntil(now_us);
  const std::size_t start = to_host->size();
  for (const hil::TimedByte& b : harness_->TakeFromFirmware()) to_host->push_back(b.byte);
  messages_.clear();
  watch_.Feed(std::span(to_host->data() + start, to_host->size() - start), now_us, &messages_);
  for (const auto& m : messages_) {
    if (const auto* t = std::get_if<link::Telemetry>(&m.payload)) state_ = t->state;
  }

  VehicleCommand cmd;
  cmd.speed_mps = harness_->motor().signed_duty_permille() / 1000.0 * max_speed_mps_;
  const double ticks = harness_->servo().present_position_ticks();
  cmd.steering_rad = (ticks - 2048.0) * rad_per_tick_;
  return cmd;
}

}  // namespace autopilot::sim
