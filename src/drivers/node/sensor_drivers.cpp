#include "autopilot/drivers/sensor_drivers.hpp"

#include <GeographicLib/LocalCartesian.hpp>
#include <cmath>

#include "autopilot/drivers/camera.hpp"
#include "autopilot/drivers/link_decode.hpp"

namespace autopilot::drivers {

namespace {
constexpr float kDegToRad = static_cast<float>(M_PI / 180.0);
// The X4 line is never quiet this long while scanning (a packet every ~8 ms).
constexpr core::DurationUs kQuietUs = 50'000;
// Three periods of the 50 Hz drive gate.
constexpr core::DurationUs kDriveCommandMaxAgeUs = 60'000;
}  // namespace

void StatsPublisher::MaybePublish(core::TimeUs now_us, const ByteIo& io,
                                  autopilot::driver_stats_t stats) {
  if (next_us_ >= 0 && now_us < next_us_) return;
  stats.source = io.Describe();
  stats.state = io.State();
  stats.reopens = io.reopens();
  MaybePublish(now_us, std::move(stats));
}

void StatsPublisher::MaybePublish(core::TimeUs now_us, autopilot::driver_stats_t stats) {
  if (next_us_ >= 0 && now_us < next_us_) return;
  next_us_ = now_us + core::kUsPerSecond;
  stats.driver = driver_;
  channel_->Publish(now_us, std::move(stats));
}

LidarDriver::LidarDriver(ByteIo* io, const drivers::X4ParserOptions& parser,
                         const drivers::X4ScanAssemblerOptions& assembler,
                         core::LatestChannel<autopilot::scan_t>* scans,
                         core::LatestChannel<autopilot::driver_stats_t>* stats)
    : io_(io), parser_(parser), assembler_(assembler), scans_(scans), stats_("lidar", stats) {}

void LidarDriver::Step(core::TaskContext& ctx) {
  // (Re)start the scan when the device has been quiet for a second: at start, and after it was
  // unplugged or reset (the X4 stops scanning on power loss).
  if (!started_ || (last_bytes_us_ >= 0 && ctx.now_us - last_bytes_us_ > core::kUsPerSecond)) {
    const auto cmd = drivers::EncodeX4Command(drivers::X4Command::kStartScan);
    io_->Write(cmd, ctx.now_us);
    started_ = true;
    last_bytes_us_ = ctx.now_us;
    parser_.Reset();
  }
  chunks_.clear();
  io_->Read(ctx.now_us, &chunks_);
  packets_.clear();
  done_.clear();
  for (const ByteChunk& c : chunks_) {
    parser_.Feed(c.bytes, c.time_us, &packets_);
    last_bytes_us_ = c.time_us;
  }
  // A packet held for the next one's timing (see X4PacketParser) is released when the line
  // goes quiet: the motor stopped, the device was unplugged.
  if (chunks_.empty() && parser_.buffered_bytes() == 0 && ctx.now_us - last_bytes_us_ > kQuietUs) {
    parser_.Flush(&packets_);
  }
  for (const auto& p : packets_) assembler_.AddPacket(p, &done_);
  for (const drivers::X4Scan& s : done_) {
    autopilot::scan_t out{};
    out.scan_frequency_hz = static_cast<float>(s.scan_frequency_hz);
    out.complete = s.complete;
    out.num_samples = static_cast<std::int32_t>(s.samples.size());
    out.angle_rad.reserve(s.samples.size());
    out.range_m.reserve(s.samples.size());
    out.time_offset_us.reserve(s.samples.size());
    for (const auto& smp : s.samples) {
      out.angle_rad.push_back(static_cast<float>(smp.angle_rad));
      out.range_m.push_back(static_cast<float>(smp.range_m));
      out.time_offset_us.push_back(static_cast<std::int32_t>(smp.time_us - s.start_time_us));
    }
    scans_->Publish(s.start_time_us, std::move(out), s.complete);
  }
  const auto& k = parser_.counters();
  autopilot::driver_stats_t st{};
  st.bytes = static_cast<std::int64_t>(k.bytes);
  st.packets = static_cast<std::int64_t>(k.packets);
  st.bad_checksum = static_cast<std::int64_t>(k.bad_checksum);
  st.resyncs = static_cast<std::int64_t>(k.resyncs);
  st.skipped_bytes = static_cast<std::int64_t>(k.skipped_bytes);
  stats_.MaybePublish(ctx.now_us, *io_, std::move(st));
}

GnssDriver::GnssDriver(ByteIo* io, const drivers::NmeaParserOptions& parser,
                       const GeoOriginDeg& origin,
                       core::LatestChannel<autopilot::gnss_fix_t>* fixes,
                       core::LatestChannel<autopilot::driver_stats_t>* stats)
    : io_(io),
      parser_(parser),
      enu_(std::make_unique<GeographicLib::LocalCartesian>(origin.lat_deg, origin.lon_deg,
                                                           origin.alt_m)),
      fixes_(fixes),
      stats_("gnss", stats) {}

GnssDriver::~GnssDriver() = default;

void GnssDriver::Step(core::TaskContext& ctx) {
  chunks_.clear();
  io_->Read(ctx.now_us, &chunks_);
  done_.clear();
  for (const ByteChunk& c : chunks_) {
    parser_.Feed(std::string_view(reinterpret_cast<const char*>(c.bytes.data()), c.bytes.size()),
                 c.time_us, &done_);
  }
  parser_.Poll(ctx.now_us, &done_);
  for (const drivers::GnssFix& f : done_) {
    autopilot::gnss_fix_t out{};
    out.utc_time_us = f.unix_time_us.value_or(0);
    out.has_fix = f.lat_deg && f.lon_deg && f.quality.value_or(0) > 0;
    if (out.has_fix) {
      out.lat_deg = *f.lat_deg;
      out.lon_deg = *f.lon_deg;
      out.alt_msl_m = static_cast<float>(f.alt_msl_m.value_or(0.0));
      // ENU of the fix: the ellipsoidal height is MSL + geoid separation (0 if not given).
      const double h = f.alt_msl_m.value_or(0.0) + f.geoid_separation_m.value_or(0.0);
      double up = 0.0;
      enu_->Forward(out.lat_deg, out.lon_deg, h, out.east_m, out.north_m, up);
    }
    out.quality = static_cast<std::int8_t>(f.quality.value_or(0));
    out.sats_used = static_cast<std::int8_t>(f.sats_used.value_or(0));
    out.hdop = static_cast<float>(f.hdop.value_or(-1.0));
    out.pdop = static_cast<float>(f.pdop.value_or(-1.0));
    out.vdop = static_cast<float>(f.vdop.value_or(-1.0));
    out.has_velocity = f.speed_mps.has_value();
    out.speed_mps = static_cast<float>(f.speed_mps.value_or(0.0));
    out.course_deg = static_cast<float>(f.course_deg.value_or(-1.0));
    out.rmc_status = f.rmc_status ? std::string(1, *f.rmc_status) : "";
    out.rmc_mode = f.mode ? std::string(1, *f.mode) : "";
    out.sats_in_view = static_cast<std::int16_t>(f.sats_in_view.value_or(0));
    const bool valid = out.has_fix;
    fixes_->Publish(f.receive_time_us, std::move(out), valid);
  }
  const auto& k = parser_.counters();
  autopilot::driver_stats_t st{};
  st.bytes = static_cast<std::int64_t>(k.bytes);
  st.packets = static_cast<std::int64_t>(k.sentences);
  st.bad_checksum = static_cast<std::int64_t>(k.bad_checksum);
  st.resyncs = static_cast<std::int64_t>(k.truncated + k.overlong);
  st.skipped_bytes = static_cast<std::int64_t>(k.skipped_bytes);
  stats_.MaybePublish(ctx.now_us, *io_, std::move(st));
}

LinkDriver::LinkDriver(ByteIo* io, core::LatestChannel<autopilot::drive_command_t>* drive,
                       const core::LatestChannel<autopilot::safety_status_t>* safety,
                       core::LatestChannel<autopilot::imu_t>* imu,
                       core::LatestChannel<autopilot::mega_state_t>* state,
                       core::LatestChannel<autopilot::driver_stats_t>* stats)
    : io_(io), drive_(drive), safety_(safety), imu_(imu), state_(state), stats_("link", stats) {}

void LinkDriver::Step(core::TaskContext& ctx) {
  chunks_.clear();
  io_->Read(ctx.now_us, &chunks_);
  messages_.clear();
  for (const ByteChunk& c : chunks_) decoder_.Feed(c.bytes, c.time_us, &messages_);
  for (const drivers::LinkMessage& m : messages_) {
    if (const auto* h = std::get_if<link::Hello>(&m.payload)) hello_ = *h;
    const auto* t = std::get_if<link::Telemetry>(&m.payload);
    if (t == nullptr) continue;
    autopilot::imu_t imu{};
    imu.firmware_time_us = t->time_us;
    for (int i = 0; i < 3; ++i) {
      imu.accel_mps2[i] =
          static_cast<float>(t->accel_raw[i]) / link::kAccelLsbPerG * link::kStandardGravityMps2;
      imu.gyro_radps[i] = static_cast<float>(t->gyro_raw[i]) / link::kGyroLsbPerDps * kDegToRad;
      imu.mag_ut[i] = static_cast<float>(t->mag_raw[i]) * link::kMagUtPerLsb;
    }
    imu_->Publish(m.receive_time_us, imu, (t->faults & link::kFaultImu) == 0);
    autopilot::mega_state_t s{};
    s.firmware_state = static_cast<std::int8_t>(t->state);
    s.firmware_state_name = drivers::FirmwareStateName(t->state);
    s.faults = t->faults;
    for (int i = 0; i < 3; ++i)
      s.ir_range_m[i] = t->ir_mm[i] == 0 ? -1.0f : static_cast<float>(t->ir_mm[i]) * 1e-3f;
    s.bump = t->bump != 0;
    s.battery_main_v = static_cast<float>(t->battery_main_mv) * 1e-3f;
    s.battery_aux_v = static_cast<float>(t->battery_aux_mv) * 1e-3f;
    s.current_a = static_cast<float>(t->current_ma) * 1e-3f;
    s.servo_position_ticks = t->servo_position_ticks;
    s.motor_duty = static_cast<float>(t->motor_duty_permille) * 1e-3f;
    s.loop_time_max_us = t->loop_time_max_us;
    s.rx_bad_frames = t->rx_bad_frames;
    s.last_command_seq = t->last_command_seq;
    s.hello_received = hello_.has_value();
    s.protocol_version = hello_ ? static_cast<std::int8_t>(hello_->protocol_version) : -1;
    if (hello_) {
      s.firmware_version = std::to_string(hello_->firmware_major) + "." +
                           std::to_string(hello_->firmware_minor) + "." +
                           std::to_string(hello_->firmware_patch);
      s.reset_cause = static_cast<std::int8_t>(hello_->reset_cause);
    }
    state_->Publish(m.receive_time_us, std::move(s));
  }
  // The command out: the gate's latest while it is fresh, else zero and disarm. A stalled gate
  // must not leave its last command driving (the firmware's own timeout is the second line).
  link::DriveCommand cmd{0, 0, 0};
  const auto d = drive_->Latest();
  if (d && d->payload.enabled && ctx.now_us - d->header.publish_time_us <= kDriveCommandMaxAgeUs) {
    cmd.speed_mmps = static_cast<std::int16_t>(std::lround(d->payload.speed_mps * 1000.0f));
    cmd.steering_mrad = static_cast<std::int16_t>(std::lround(d->payload.steering_rad * 1000.0f));
    cmd.flags = link::kDriveArm;
  }
  // The supervisor asks once per verdict to clear a latched stop (its condition is gone).
  if (const auto v = safety_ ? safety_->Latest() : nullptr;
      v && v->payload.clear_firmware_latch && v->header.seq != last_clear_seq_) {
    last_clear_seq_ = v->header.seq;
    io_->Write(drivers::EncodeLinkFrame(link::ClearLatch{0xff}, tx_seq_++), ctx.now_us);
  }
  io_->Write(drivers::EncodeLinkFrame(cmd, tx_seq_++), ctx.now_us);
  const auto& k = decoder_.counters();
  autopilot::driver_stats_t st{};
  st.bytes = k.bytes;
  st.packets = k.frames;
  st.bad_checksum = k.bad_crc;
  st.resyncs = k.bad_cobs + k.oversize;
  st.skipped_bytes = k.skipped_bytes;
  stats_.MaybePublish(ctx.now_us, *io_, std::move(st));
}

CameraDriver::CameraDriver(std::unique_ptr<drivers::RgbdCamera> camera, double max_rate_hz,
                           core::LatestChannel<perception::DepthFrame>* frames,
                           core::LatestChannel<autopilot::driver_stats_t>* stats)
    : camera_(std::move(camera)),
      min_gap_us_(core::FromSeconds(0.9 / max_rate_hz)),
      frames_(frames),
      stats_("camera", stats) {}

CameraDriver::~CameraDriver() = default;

void CameraDriver::Step(core::TaskContext& ctx) {
  drivers::RgbdFrame f;
  if (camera_->Step(ctx.now_us, &f) &&
      (last_frame_us_ < 0 || f.time_us - last_frame_us_ >= min_gap_us_)) {
    last_frame_us_ = f.time_us;
    perception::DepthFrame out;
    out.time_us = f.time_us;
    out.width = f.width;
    out.height = f.height;
    out.depth_m = std::move(f.depth_m);
    out.rgb = std::move(f.rgb);
    bytes_ += static_cast<std::int64_t>(out.depth_m.size() * sizeof(float) + out.rgb.size());
    frames_->Publish(out.time_us, std::move(out));
    ++published_;
  }
  const drivers::RgbdCameraCounters k = camera_->counters();
  autopilot::driver_stats_t st{};
  st.source = camera_->Describe();
  st.state = camera_->State();
  st.bytes = bytes_;
  st.packets = published_;
  st.bad_checksum = static_cast<std::int64_t>(k.bad_frames);
  st.resyncs = static_cast<std::int64_t>(k.unpaired);
  st.reopens = static_cast<std::int64_t>(k.reopens);
  stats_.MaybePublish(ctx.now_us, std::move(st));
}

}  // namespace autopilot::drivers
