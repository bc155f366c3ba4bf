#include "autopilot/sim/mega_model.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace autopilot::sim {

namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

std::int16_t SaturateI16(double v) {
  return static_cast<std::int16_t>(std::clamp(std::lround(v), -32768L, 32767L));
}

std::uint16_t ClampU16(double v) {
  return static_cast<std::uint16_t>(std::clamp(std::lround(v), 0L, 65535L));
}

}  // namespace

core::Status ImuModelOptions::Validate() const {
  if (!(accel_noise_density_ug_rthz >= 0 && accel_noise_density_ug_rthz <= 10000)) {
    return core::InvalidArgumentError("accel_noise_density_ug_rthz must be in [0, 10000]");
  }
  if (!(gyro_noise_density_dps_rthz >= 0 && gyro_noise_density_dps_rthz <= 1)) {
    return core::InvalidArgumentError("gyro_noise_density_dps_rthz must be in [0, 1]");
  }
  if (!(noise_bandwidth_hz > 0 && noise_bandwidth_hz <= 1000)) {
    return core::InvalidArgumentError("noise_bandwidth_hz must be in (0, 1000]");
  }
  if (!(gyro_bias_initial_max_dps >= 0 && gyro_bias_initial_max_dps <= 10) ||
      !(gyro_bias_walk_dps_rts >= 0 && gyro_bias_walk_dps_rts <= 1) ||
      !(accel_bias_initial_max_mg >= 0 && accel_bias_initial_max_mg <= 200) ||
      !(mag_noise_ut >= 0 && mag_noise_ut <= 10)) {
    return core::InvalidArgumentError("IMU bias or noise out of range");
  }
  return core::Status::Ok();
}

core::Status MegaModelOptions::Validate() const {
  AUTOPILOT_RETURN_IF_ERROR(imu.Validate());
  if (!(failsafe_timeout_s >= 0.05 && failsafe_timeout_s <= 1.0)) {
    return core::InvalidArgumentError("failsafe_timeout_s must be in [0.05, 1]");
  }
  if (!(ir_stop_m > 0.04 && ir_stop_m <= 0.3))
    return core::InvalidArgumentError("ir_stop_m must be in (0.04, 0.3]");
  if (!(telemetry_period_s > 0 && telemetry_period_s <= 0.1)) {
    return core::InvalidArgumentError("telemetry_period_s must be in (0, 0.1]");
  }
  if (!(battery_main_full_v > battery_main_empty_v && battery_main_empty_v > 0 &&
        battery_capacity_mah > 0)) {
    return core::InvalidArgumentError("battery figures inconsistent");
  }
  return core::Status::Ok();
}

double MegaModel::IrVoltage(double range_m) {
  // GP2Y0A41SK0F: d_cm = 12.08 * V^-1.058 over 4-30 cm (a common fit of the data-sheet curve).
  const auto at = [](double d_cm) { return std::pow(12.08 / d_cm, 1.0 / 1.058); };
  const double d_cm = range_m * 100.0;
  if (d_cm >= 4.0) return at(std::min(d_cm, 80.0));
  // Nearer than 4 cm the output falls again: a close object reads as a far one.
  return at(4.0) * std::max(d_cm, 0.0) / 4.0;
}

double MegaModel::IrRangeFromVoltage(double volts) {
  if (volts <= 0.05) return 1.0;
  return 0.01 * 12.08 * std::pow(volts, -1.058);
}

MegaModel::MegaModel(const MegaModelOptions& options, std::uint64_t seed)
    : options_(options), rng_(seed) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int i = 0; i < 3; ++i) {
    gyro_bias_dps_[i] = options_.imu.gyro_bias_initial_max_dps * unit(rng_);
    accel_bias_g_[i] = options_.imu.accel_bias_initial_max_mg * 1e-3 * unit(rng_);
  }
}

void MegaModel::ReceiveFromHost(std::span<const std::uint8_t> bytes, core::TimeUs now_us) {
  rx_.clear();
  decoder_.Feed(bytes, now_us, &rx_);
  for (const auto& m : rx_) Handle(m, now_us);
}

void MegaModel::Handle(const drivers::LinkMessage& m, core::TimeUs now_us) {
  if (const auto* c = std::get_if<link::DriveCommand>(&m.payload)) {
    command_ = *c;
    last_command_us_ = now_us;
    last_command_seq_ = m.seq;
    if (state_ == link::kStopLatched) return;  // only a latch clear leaves this state
    if (c->flags & link::kDriveArm) {
      state_ = link::kArmed;
      faults_ &= static_cast<std::uint8_t>(~link::kFaultLinkTimeout);
    } else {
      state_ = link::kDisarmed;
    }
  } else if (const auto* cl = std::get_if<link::ClearLatch>(&m.payload)) {
    // Cleared only for the bits asked for whose condition is gone.
    faults_ &= static_cast<std::uint8_t>(~(cl->faults & ~active_conditions_));
    constexpr std::uint8_t kLatching =
        link::kFaultBump | link::kFaultIrLeft | link::kFaultIrCentre | link::kFaultIrRight;
    if (state_ == link::kStopLatched && (faults_ & kLatching) == 0) state_ = link::kDisarmed;
  } else if (const auto* cfg = std::get_if<link::SetConfig>(&m.payload)) {
    options_.failsafe_timeout_s =
        std::clamp(cfg->failsafe_timeout_ms, std::uint16_t{50}, std::uint16_t{1000}) * 1e-3;
    options_.ir_stop_m = cfg->ir_stop_mm * 1e-3;
  }
}

link::Telemetry MegaModel::Sense(core::TimeUs now_us, const VehicleState& truth,
                                 const MegaSensorInputs& in, double dt_s) {
  const ImuModelOptions& o = options_.imu;
  link::Telemetry t{};
  t.time_us = static_cast<std::uint32_t>(now_us & 0xffffffff);
  // Gyro: yaw rate plus a drifting bias and white noise.
  const double gyro_sigma = o.gyro_noise_density_dps_rthz * std::sqrt(o.noise_bandwidth_hz);
  for (int i = 0; i < 3; ++i)
    gyro_bias_dps_[i] += o.gyro_bias_walk_dps_rts * std::sqrt(dt_s) * normal_(rng_);
  const double rate_dps[3] = {0.0, 0.0, truth.yaw_rate_radps * kDegPerRad};
  for (int i = 0; i < 3; ++i) {
    t.gyro_raw[i] = SaturateI16((rate_dps[i] + gyro_bias_dps_[i] + gyro_sigma * normal_(rng_)) *
                                link::kGyroLsbPerDps);
  }
  // Accelerometer: specific force on flat ground (longitudinal, centripetal, +1 g up).
  const double g = link::kStandardGravityMps2;
  const double force_g[3] = {truth.acceleration_mps2 / g,
                             truth.speed_mps * truth.yaw_rate_radps / g, 1.0};
  const double accel_sigma_g =
      o.accel_noise_density_ug_rthz * 1e-6 * std::sqrt(o.noise_bandwidth_hz);
  for (int i = 0; i < 3; ++i) {
    t.accel_raw[i] = SaturateI16((force_g[i] + accel_bias_g_[i] + accel_sigma_g * normal_(rng_)) *
                                 link::kAccelLsbPerG);
  }
  // Magnetometer: the earth's field in body axes (level), plus the chassis's hard iron.
  const double c = std::cos(truth.yaw_rad);
  const double s = std::sin(truth.yaw_rad);
  const double field[3] = {c * o.earth_field_east_ut + s * o.earth_field_north_ut,
                           -s * o.earth_field_east_ut + c * o.earth_field_north_ut,
                           o.earth_field_up_ut};
  for (int i = 0; i < 3; ++i) {
    t.mag_raw[i] = SaturateI16((field[i] + o.mag_hard_iron_ut[i] + o.mag_noise_ut * normal_(rng_)) /
                               link::kMagUtPerLsb);
  }
  // IR: the SHARP curve, its noise and the 10-bit ADC, converted back as the firmware does.
  for (int i = 0; i < 3; ++i) {
    const double r = in.ir_range_m[i];
    double volts = r < 0 ? 0.0 : IrVoltage(r) + options_.ir_voltage_noise_v * normal_(rng_);
    volts = std::round(std::clamp(volts, 0.0, 5.0) / 5.0 * 1023.0) * 5.0 / 1023.0;
    const double d = IrRangeFromVoltage(volts);
    t.ir_mm[i] = d <= 0.30 ? ClampU16(d * 1000.0) : 0;
  }
  t.bump = in.bump ? 1 : 0;
  // Battery: linear discharge with the charge used, sag under load.
  const double current_a =
      options_.idle_current_a + options_.motor_current_a * std::abs(last_duty_);
  used_mah_ += current_a * 1000.0 * dt_s / 3600.0;
  const double soc = std::clamp(1.0 - used_mah_ / options_.battery_capacity_mah, 0.0, 1.0);
  const double main_v = options_.battery_main_empty_v +
                        soc * (options_.battery_main_full_v - options_.battery_main_empty_v) -
                        options_.battery_internal_ohm * current_a;
  t.battery_main_mv = ClampU16(main_v * 1000.0);
  t.battery_aux_mv = ClampU16((11.1 + 1.5 * soc) * 1000.0);
  t.current_ma = SaturateI16(current_a * 1000.0);
  t.board_temp_cdeg = 3500;
  // Servo: the MX-28's position for the steering angle (centre 2048, about 750 ticks per rad).
  t.servo_position_ticks = ClampU16(2048.0 + truth.steering_rad * 750.0);
  t.servo_temp_c = 40;
  t.loop_time_max_us = 900;
  return t;
}

VehicleCommand MegaModel::Step(core::TimeUs now_us, const VehicleState& truth,
                               const MegaSensorInputs& in, std::vector<std::uint8_t>* to_host) {
  const double dt_s =
      last_step_us_ < 0 ? options_.telemetry_period_s : core::ToSeconds(now_us - last_step_us_);
  last_step_us_ = now_us;
  if (!hello_sent_) {
    const auto hello =
        drivers::EncodeLinkFrame(link::Hello{link::kProtocolVersion, 0, 1, 0, 0x01}, tx_seq_++);
    to_host->insert(to_host->end(), hello.begin(), hello.end());
    hello_sent_ = true;
    next_telemetry_us_ = now_us;
  }
  // Failsafe: the firmware never keeps driving on an old command.
  if (state_ == link::kArmed &&
      (last_command_us_ < 0 ||
       core::ToSeconds(now_us - last_command_us_) > options_.failsafe_timeout_s)) {
    state_ = link::kFailsafe;
    faults_ |= link::kFaultLinkTimeout;
  }
  // Latched stops: bump always; IR when driving towards the obstacle.
  const double speed_cmd = command_.speed_mmps * 1e-3;
  std::uint8_t latch = in.bump ? link::kFaultBump : 0;
  const std::uint8_t ir_bits[3] = {link::kFaultIrLeft, link::kFaultIrCentre, link::kFaultIrRight};
  for (int i = 0; i < 3; ++i) {
    if (in.ir_range_m[i] >= 0 && in.ir_range_m[i] < options_.ir_stop_m && speed_cmd > 0)
      latch |= ir_bits[i];
  }
  active_conditions_ = latch;
  if (latch != 0 && (state_ == link::kArmed || state_ == link::kStopLatched)) {
    state_ = link::kStopLatched;
    faults_ |= latch;
  }
  VehicleCommand out;
  if (state_ == link::kArmed) {
    out.speed_mps = speed_cmd;
    out.steering_rad = command_.steering_mrad * 1e-3;
  }
  last_duty_ = std::clamp(out.speed_mps / options_.max_speed_mps, -1.0, 1.0);
  if (first_step_us_ < 0) first_step_us_ = now_us;
  if (now_us >= next_telemetry_us_) {
    link::Telemetry t = Sense(now_us, truth, in, dt_s);
    const double t_s = core::ToSeconds(now_us - first_step_us_);
    if (options_.battery_low_at_s >= 0 && t_s >= options_.battery_low_at_s) {
      t.battery_main_mv =
          std::min(t.battery_main_mv, ClampU16(options_.battery_low_fault_v * 1000.0));
    }
    if (options_.imu_freeze_from_s >= 0 && t_s >= options_.imu_freeze_from_s &&
        t_s < options_.imu_freeze_from_s + options_.imu_freeze_for_s) {
      std::copy(std::begin(last_imu_.accel_raw), std::end(last_imu_.accel_raw),
                std::begin(t.accel_raw));
      std::copy(std::begin(last_imu_.gyro_raw), std::end(last_imu_.gyro_raw),
                std::begin(t.gyro_raw));
      std::copy(std::begin(last_imu_.mag_raw), std::end(last_imu_.mag_raw), std::begin(t.mag_raw));
    } else {
      last_imu_ = t;
    }
    t.state = state_;
    t.faults = faults_;
    t.last_command_seq = last_command_seq_;
    t.motor_duty_permille = SaturateI16(last_duty_ * 1000.0);
    t.rx_bad_frames =
        static_cast<std::uint16_t>(decoder_.counters().bad_crc + decoder_.counters().bad_cobs +
                                   decoder_.counters().bad_length);
    const auto frame = drivers::EncodeLinkFrame(t, tx_seq_++);
    to_host->insert(to_host->end(), frame.begin(), frame.end());
    while (next_telemetry_us_ <= now_us)
      next_telemetry_us_ += core::FromSeconds(options_.telemetry_period_s);
  }
  return out;
}

}  // namespace autopilot::sim
