#pragma once
// The simulator of `autopilot sim`: the world of a site, the vehicle, and the robot's devices
// (YDLIDAR X4, NEO-M8N GNSS, the Arduino Mega with its sensors) producing the same bytes, at the
// same line timing, as the real ones, for the real drivers to read.
// Time is an input (sim time on the process's virtual clock, us); Step is called at 100 Hz.
// Frames: map = ENU of the site origin; base_link = the vehicle's rear-axle centre.
// Thread-safety: one owner (the simulator task). Deterministic for a given seed.

#include <array>
#include <cstdint>
#include <memory>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/drivers/nmea_encoder.hpp"
#include "autopilot/drivers/ydlidar_x4_emitter.hpp"
#include "autopilot/sim/gnss_receiver_model.hpp"
#include "autopilot/sim/mega_model.hpp"
#include "autopilot/sim/vehicle.hpp"
#include "autopilot/sim/world.hpp"

namespace autopilot::sim {

struct BytesAt {
  core::TimeUs time_us = 0;  // arrival of the last byte at the host
  std::vector<std::uint8_t> bytes;
};

struct DeviceBytes {
  std::vector<BytesAt> lidar;
  std::vector<BytesAt> gnss;
  std::vector<BytesAt> link;
};

// Faults of the simulated devices, in sim seconds; a negative start disables one. The GNSS
// receiver's own faults (silent, frozen, jump, delay) are in gnss.faults.
struct DeviceFaultOptions {
  double lidar_silent_from_s = -1.0;  // no bytes at all for lidar_silent_for_s
  double lidar_silent_for_s = 0.0;
  double lidar_garbage_bytes_per_s = 0.0;  // random bytes mixed into the lidar stream, [0, 1e5]
  double link_silent_from_s = -1.0;        // the Mega's telemetry stops for link_silent_for_s
  double link_silent_for_s = 0.0;
  double link_garbage_bytes_per_s = 0.0;
  double gnss_garbage_bytes_per_s = 0.0;  // random bytes mixed into the receiver's NMEA
  // The garbage rates apply in [garbage_from_s, garbage_from_s + garbage_for_s) only.
  double garbage_from_s = 0.0;
  double garbage_for_s = 1e7;
};

// Scripted events of the world and the operator, in sim seconds; a negative time disables one.
struct ScriptedEvents {
  // A person steps out from beside the car's path, step_out_ahead_m in front of its bumper,
  // and walks across it (from the car's left for step_out_side +1, right for -1) and away.
  double step_out_at_s = -1.0;
  double step_out_ahead_m = 1.5;
  int step_out_side = 1;
  double step_out_speed_mps = 1.0;
  // The operator's e-stop, then its release and a signed resume estop_hold_s later.
  double estop_at_s = -1.0;
  double estop_hold_s = 5.0;
};

// An IR ranger's mount in base_link: x ahead of the rear axle, y left, its axis' yaw.
struct IrMount {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

struct SimulationOptions {
  std::string site_path;  // maps/<site>/site.toml
  std::uint64_t seed = 1;
  // Start: on the road nearest to this named place's entrance (or position), facing along the
  // road; or an explicit pose; without either, the start of the longest road segment.
  std::string start_place;
  bool has_start_pose = false;
  double start_x_m = 0.0;
  double start_y_m = 0.0;
  double start_yaw_rad = 0.0;
  VehicleOptions vehicle;
  // Per run, the vehicle's speed_gain is drawn uniformly from 1 +- this by the seed (a motor
  // that is not the duty map's: what dead reckoning from the duty has to live with), [0, 0.3].
  double motor_gain_error = 0.0;
  MegaModelOptions mega;
  drivers::X4EmitterOptions lidar;
  GnssReceiverOptions gnss;  // origin and seed are filled from the site and `seed`
  drivers::NmeaEncoderOptions nmea;
  double gnss_rate_hz = 5.0;       // [1, 10]
  int gnss_baud = 38400;           // the receiver's UART, [4800, 921600]
  // The receiver's transmit buffer, bytes [256, 1 MiB]: an epoch's sentences queue behind the
  // UART, and one that does not fit is lost (a u-blox receiver reports it in MON-TXBUF). More
  // sentences a second than the baud carries lag the fixes by at most this many bytes' time.
  int gnss_tx_buffer_bytes = 4096;
  double lidar_ahead_m = 0.12;     // lidar centre ahead of the rear axle
  double antenna_height_m = 0.35;  // GNSS antenna above ground
  double antenna_x_m = 0.0;        // ... and its lever arm in base_link
  double antenna_y_m = 0.0;
  // The IR rangers on the front bumper (left, centre, right) in base_link, and their height.
  std::array<IrMount, 3> ir_mounts = {{{0.34, 0.12, 0.5}, {0.355, 0.0, 0.0}, {0.34, -0.12, -0.5}}};
  double ir_height_m = 0.08;
  DeviceFaultOptions faults;
  ScriptedEvents events;
  // Obstacles placed where the caller says (World::Options::placed_boxes); empty by default.
  std::vector<PlacedBox> placed_boxes;
  // Pedestrians give way to the vehicle (World::SetKeepOut around its footprint); off by default.
  bool pedestrians_yield = false;
  // People wait about a metre from a moving robot, not a step in front of it (closer than its
  // stopping distance plus the sensing latency, ~0.5 m at 0.8 m/s, no robot can avoid them).
  double pedestrian_yield_margin_m = 0.8;  // beyond the footprint's circumscribed circle
  // Kept waiting (World::Options::pedestrian_patience_s), they walk around it this far beyond
  // the circumscribed circle, off the way if it is narrow; 0: they wait until it moves.
  double pedestrian_pass_margin_m = 0.4;
  double pedestrian_patience_s = 4.0;  // World::Options::pedestrian_patience_s
  core::Status Validate() const;
};

struct CollisionReport {
  bool collided = false;
  core::TimeUs time_us = 0;
  std::string with;  // "building", "parked_car", "pedestrian"...
};

class Simulation {
 public:
  // `mega`: the device standing in for the Mega (the real firmware in simavr); null = the
  // built-in MegaModel.
  static core::StatusOr<std::unique_ptr<Simulation>> Create(
      const SimulationOptions& options, std::unique_ptr<MegaDevice> mega = nullptr);

  // Bytes the drivers wrote to the devices.
  void HostToLidar(std::span<const std::uint8_t> bytes, core::TimeUs now_us);
  void HostToLink(std::span<const std::uint8_t> bytes, core::TimeUs now_us);
  // Advances everything to `now_us` and appends the bytes that have reached the host by then.
  void Step(core::TimeUs now_us, DeviceBytes* out);

  const VehicleState& vehicle() const { return vehicle_.state(); }
  const World& world() const { return world_; }
  const CollisionReport& collision() const { return collision_; }
  // NMEA sentences the receiver's full transmit buffer lost (SimulationOptions::
  // gnss_tx_buffer_bytes).
  std::int64_t gnss_sentences_lost() const { return gnss_sentences_lost_; }
  bool on_drivable() const { return on_drivable_; }
  std::uint8_t firmware_state() const { return mega_->state(); }

 private:
  Simulation(const SimulationOptions& options, World world, std::unique_ptr<MegaDevice> mega);
  void StepLidar(core::TimeUs now_us, DeviceBytes* out);
  void StepGnss(core::TimeUs now_us, DeviceBytes* out);
  void AddGarbage(double rate_per_s, double dt_s, core::TimeUs now_us, std::vector<BytesAt>* out);
  MegaSensorInputs SenseForMega() const;

  SimulationOptions options_;
  World world_;
  Vehicle vehicle_;
  std::unique_ptr<MegaDevice> mega_;
  drivers::X4Emitter lidar_;
  GnssReceiverModel gnss_;
  std::mt19937_64 rng_;
  VehicleCommand command_;
  CollisionReport collision_;
  bool on_drivable_ = true;
  bool stepped_out_ = false;  // events.step_out_at_s has been played
  core::TimeUs start_us_ = -1;
  core::TimeUs last_us_ = -1;
  core::TimeUs next_gnss_us_ = 0;
  core::TimeUs gnss_line_free_us_ = 0;
  std::int64_t gnss_sentences_lost_ = 0;
  std::vector<drivers::X4Chunk> lidar_pending_;
  std::vector<BytesAt> gnss_pending_;
};

}  // namespace autopilot::sim
