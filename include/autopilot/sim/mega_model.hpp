#pragma once
// The simulator's built-in stand-in for the Arduino Mega: the firmware's behaviour (arming,
// the drive-command timeout failsafe, the latched bump/IR stop) and its sensors (MPU9250 with
// noise and bias drift, three SHARP GP2Y0A41 IR rangers through their voltage curve and the
// 10-bit ADC, bump switch, battery packs, MX-28 steering servo), speaking the real link
// protocol (firmware/link_protocol.h) byte for byte. `autopilot sim --firmware ELF` (issue 4)
// replaces it with the real firmware in simavr.
// Frames: IMU axes = base_link (x forward, y left, z up); the vehicle state is in map (ENU).
// Thread-safety: one owner. Deterministic for a given seed.

#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/drivers/link.hpp"
#include "autopilot/sim/mega_device.hpp"
#include "autopilot/sim/vehicle.hpp"

namespace autopilot::sim {

struct ImuModelOptions {
  double accel_noise_density_ug_rthz = 300.0;  // MPU9250 data sheet, [0, 10000]
  double gyro_noise_density_dps_rthz = 0.01;   // data sheet, [0, 1]
  double noise_bandwidth_hz = 41.0;            // DLPF_CFG 3, (0, 1000]
  double gyro_bias_initial_max_dps = 1.0;      // per axis, uniform +-, [0, 10]
  double gyro_bias_walk_dps_rts = 0.005;       // bias random walk, deg/s per sqrt(s), [0, 1]
  double accel_bias_initial_max_mg = 40.0;     // per axis, uniform +-, [0, 200]
  double mag_noise_ut = 0.3;                   // per axis, [0, 10]
  double earth_field_east_ut = 0.8;            // the site's field (central Europe), ENU
  double earth_field_north_ut = 21.0;
  double earth_field_up_ut = -43.0;
  double mag_hard_iron_ut[3] = {12.0, -7.0, 30.0};  // the chassis's offset, body axes
  core::Status Validate() const;
};

struct MegaModelOptions {
  ImuModelOptions imu;
  double failsafe_timeout_s = 0.2;    // no valid drive command this long -> FAILSAFE
  double ir_stop_m = 0.12;            // IR nearer than this while moving towards it -> stop
  double telemetry_period_s = 0.01;   // 100 Hz
  double max_speed_mps = 1.5;         // for the duty reading
  double ir_voltage_noise_v = 0.01;   // SHARP output noise, V
  double battery_main_full_v = 25.2;  // 6S
  double battery_main_empty_v = 21.0;
  double battery_capacity_mah = 5000.0;
  double battery_internal_ohm = 0.05;
  double idle_current_a = 0.8;   // Jetson and sensors from the main pack
  double motor_current_a = 3.0;  // at full duty
  // Fault: the IMU's values freeze (the same counts repeated, a stuck sensor) in
  // [imu_freeze_from_s, imu_freeze_from_s + imu_freeze_for_s) of the model's time; < 0 = never.
  double imu_freeze_from_s = -1.0;
  double imu_freeze_for_s = 0.0;
  // Fault: from battery_low_at_s of the model's time the main pack reads at most
  // battery_low_fault_v (a pack run down early: below the supervisor's low threshold, above
  // its critical one); < 0 = never.
  double battery_low_at_s = -1.0;
  double battery_low_fault_v = 21.3;
  core::Status Validate() const;
};

class MegaModel final : public MegaDevice {
 public:
  MegaModel(const MegaModelOptions& options, std::uint64_t seed);

  // Bytes the host wrote since the last call (drive commands, config, latch clears).
  void ReceiveFromHost(std::span<const std::uint8_t> bytes, core::TimeUs now_us) override;
  // One control cycle at `now_us`: the command the firmware gives the motor and the servo.
  // Appends a telemetry frame to `to_host` when one is due.
  VehicleCommand Step(core::TimeUs now_us, const VehicleState& truth, const MegaSensorInputs& in,
                      std::vector<std::uint8_t>* to_host) override;

  std::uint8_t state() const override { return state_; }
  std::uint8_t faults() const { return faults_; }
  const drivers::LinkCounters& rx_counters() const { return decoder_.counters(); }
  // The sensors' truth for round-trip tests.
  double gyro_bias_z_dps() const { return gyro_bias_dps_[2]; }

  // The SHARP GP2Y0A41 curve: output voltage at a distance, and its inverse as the firmware
  // uses it (valid 4-30 cm; nearer than 4 cm the output folds back).
  static double IrVoltage(double range_m);
  static double IrRangeFromVoltage(double volts);

 private:
  void Handle(const drivers::LinkMessage& m, core::TimeUs now_us);
  link::Telemetry Sense(core::TimeUs now_us, const VehicleState& truth, const MegaSensorInputs& in,
                        double dt_s);

  MegaModelOptions options_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  drivers::LinkDecoder decoder_;
  std::vector<drivers::LinkMessage> rx_;
  std::uint8_t state_ = link::kDisarmed;
  std::uint8_t faults_ = 0;
  std::uint8_t active_conditions_ = 0;  // bump/IR conditions present at the last step
  link::DriveCommand command_{};
  core::TimeUs last_command_us_ = -1;
  std::uint16_t last_command_seq_ = 0;
  std::uint16_t tx_seq_ = 0;
  bool hello_sent_ = false;
  core::TimeUs next_telemetry_us_ = 0;
  core::TimeUs last_step_us_ = -1;
  double gyro_bias_dps_[3] = {0, 0, 0};
  double accel_bias_g_[3] = {0, 0, 0};
  double used_mah_ = 0.0;
  core::TimeUs first_step_us_ = -1;
  link::Telemetry last_imu_{};  // the counts a frozen IMU repeats
  double last_duty_ = 0.0;
};

}  // namespace autopilot::sim
