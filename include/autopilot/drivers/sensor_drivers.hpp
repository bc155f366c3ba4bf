#pragma once
// The driver shells of the task table: each reads its ByteIo, runs the protocol core from
// src/drivers, converts to the LCM types at this one boundary and publishes. The same shells run
// on the robot (serial ports, network) and in the simulator (the simulated devices' bytes).
// Thread-safety: each shell is stepped by its own task only.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "autopilot/core/channel.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/drive_command_t.hpp"
#include "autopilot/driver_stats_t.hpp"
#include "autopilot/drivers/byte_io.hpp"
#include "autopilot/drivers/link.hpp"
#include "autopilot/drivers/nmea.hpp"
#include "autopilot/drivers/ydlidar_x4.hpp"
#include "autopilot/gnss_fix_t.hpp"
#include "autopilot/imu_t.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/perception/camera_frames.hpp"
#include "autopilot/safety_status_t.hpp"
#include "autopilot/scan_t.hpp"

namespace GeographicLib {
class LocalCartesian;
}
namespace autopilot::drivers {
class RgbdCamera;
}

namespace autopilot::drivers {

// Publishes a driver's counters on its stats channel once a second.
class StatsPublisher {
 public:
  StatsPublisher(std::string driver, core::LatestChannel<autopilot::driver_stats_t>* channel)
      : driver_(std::move(driver)), channel_(channel) {}
  void MaybePublish(core::TimeUs now_us, const ByteIo& io, autopilot::driver_stats_t stats);
  // For a driver without a ByteIo: `stats` carries its own source, state and reopens.
  void MaybePublish(core::TimeUs now_us, autopilot::driver_stats_t stats);

 private:
  std::string driver_;
  core::LatestChannel<autopilot::driver_stats_t>* channel_;
  core::TimeUs next_us_ = -1;
};

class LidarDriver {
 public:
  LidarDriver(ByteIo* io, const drivers::X4ParserOptions& parser,
              const drivers::X4ScanAssemblerOptions& assembler,
              core::LatestChannel<autopilot::scan_t>* scans,
              core::LatestChannel<autopilot::driver_stats_t>* stats);
  void Step(core::TaskContext& ctx);

 private:
  ByteIo* io_;
  drivers::X4PacketParser parser_;
  drivers::X4ScanAssembler assembler_;
  core::LatestChannel<autopilot::scan_t>* scans_;
  StatsPublisher stats_;
  bool started_ = false;
  core::TimeUs last_bytes_us_ = -1;
  std::vector<ByteChunk> chunks_;
  std::vector<drivers::X4Packet> packets_;
  std::vector<drivers::X4Scan> done_;
};

struct GeoOriginDeg {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double alt_m = 0.0;
};

class GnssDriver {
 public:
  GnssDriver(ByteIo* io, const drivers::NmeaParserOptions& parser, const GeoOriginDeg& origin,
             core::LatestChannel<autopilot::gnss_fix_t>* fixes,
             core::LatestChannel<autopilot::driver_stats_t>* stats);
  ~GnssDriver();
  void Step(core::TaskContext& ctx);

 private:
  ByteIo* io_;
  drivers::NmeaParser parser_;
  std::unique_ptr<GeographicLib::LocalCartesian> enu_;
  core::LatestChannel<autopilot::gnss_fix_t>* fixes_;
  StatsPublisher stats_;
  std::vector<ByteChunk> chunks_;
  std::vector<drivers::GnssFix> done_;
};

class LinkDriver {
 public:
  LinkDriver(ByteIo* io, core::LatestChannel<autopilot::drive_command_t>* drive,
             const core::LatestChannel<autopilot::safety_status_t>* safety,
             core::LatestChannel<autopilot::imu_t>* imu,
             core::LatestChannel<autopilot::mega_state_t>* state,
             core::LatestChannel<autopilot::driver_stats_t>* stats);
  // Reads the firmware's telemetry, then sends the current drive command (every step: the
  // firmware stops the motor by itself when these stop coming).
  void Step(core::TaskContext& ctx);

 private:
  ByteIo* io_;
  drivers::LinkDecoder decoder_;
  core::LatestChannel<autopilot::drive_command_t>* drive_;
  const core::LatestChannel<autopilot::safety_status_t>* safety_;
  std::int64_t last_clear_seq_ = -1;  // the safety verdict whose latch clear was sent
  std::optional<link::Hello> hello_;
  core::LatestChannel<autopilot::imu_t>* imu_;
  core::LatestChannel<autopilot::mega_state_t>* state_;
  StatsPublisher stats_;
  std::uint16_t tx_seq_ = 0;
  std::vector<ByteChunk> chunks_;
  std::vector<drivers::LinkMessage> messages_;
};

// The robot's RGB-D camera (camera.source): polls the camera's sources, publishes DEPTH_IMAGE
// at max_rate_hz at most (newest frame first: a frame due sooner than 0.9 of the period after
// the last one is dropped), and CAMERA_STATS once a second (packets and bytes = frames published,
// bad_checksum = frames refused, resyncs = depth frames without colour).
class CameraDriver {
 public:
  CameraDriver(std::unique_ptr<drivers::RgbdCamera> camera, double max_rate_hz,
               core::LatestChannel<perception::DepthFrame>* frames,
               core::LatestChannel<autopilot::driver_stats_t>* stats);
  ~CameraDriver();
  void Step(core::TaskContext& ctx);

 private:
  std::unique_ptr<drivers::RgbdCamera> camera_;
  core::DurationUs min_gap_us_;
  core::LatestChannel<perception::DepthFrame>* frames_;
  StatsPublisher stats_;
  core::TimeUs last_frame_us_ = -1;
  std::int64_t published_ = 0;
  std::int64_t bytes_ = 0;  // of the frames published
};

}  // namespace autopilot::drivers
