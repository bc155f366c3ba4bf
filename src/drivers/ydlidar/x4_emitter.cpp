// X4Emitter: the simulated X4's command handling, sample model and packet encoder.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "autopilot/drivers/ydlidar_x4_emitter.hpp"

namespace autopilot::drivers {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Bytes per second the scan stream needs, with the worst packet split: full packets, one short
// packet and one zero packet (10 header bytes each) per revolution.
double ScanLineLoadBytesPerS(double scan_frequency_hz, double sample_rate_hz,
                             int max_samples_per_packet) {
  const double packets_per_s = sample_rate_hz / max_samples_per_packet + 2.0 * scan_frequency_hz;
  return 2.0 * sample_rate_hz + static_cast<double>(kX4PacketHeaderBytes) * packets_per_s;
}

bool LineCarries(double scan_frequency_hz, const X4EmitterOptions& o) {
  const double capacity_bytes_per_s = static_cast<double>(o.baud_rate) / o.bits_per_byte;
  return ScanLineLoadBytesPerS(scan_frequency_hz, o.sample_rate_hz, o.max_samples_per_packet) <
         0.98 * capacity_bytes_per_s;
}

double RobotAngleRad(double mount_yaw_rad, double device_deg) {
  double a = mount_yaw_rad - device_deg * kPi / 180.0;
  a -= 2.0 * kPi * std::floor((a + kPi) / (2.0 * kPi));
  if (a >= kPi) a -= 2.0 * kPi;
  if (a < -kPi) a = -kPi;
  return a;
}

void PutLe16(std::vector<std::uint8_t>* out, std::uint16_t v) {
  out->push_back(static_cast<std::uint8_t>(v & 0xFFu));
  out->push_back(static_cast<std::uint8_t>(v >> 8));
}

}  // namespace

core::Status X4EmitterOptions::Validate() const {
  const auto in = [](double v, double lo, double hi) { return v > lo && v <= hi; };
  if (!in(scan_frequency_hz, 0.0, 15.0)) {
    return core::InvalidArgumentError("scan_frequency_hz must be in (0, 15]");
  }
  if (!in(sample_rate_hz, 0.0, 100'000.0)) {
    return core::InvalidArgumentError("sample_rate_hz must be in (0, 100000]");
  }
  if (!(baud_rate >= 1200 && baud_rate <= 4'000'000)) {
    return core::InvalidArgumentError("baud_rate must be in [1200, 4000000]");
  }
  if (!(bits_per_byte >= 8 && bits_per_byte <= 13)) {
    return core::InvalidArgumentError("bits_per_byte must be in [8, 13]");
  }
  if (!(measurement_to_send_us >= 0 && measurement_to_send_us <= 100'000)) {
    return core::InvalidArgumentError("measurement_to_send_us must be in [0, 100000]");
  }
  if (!(reply_delay_us >= 0 && reply_delay_us <= core::kUsPerSecond)) {
    return core::InvalidArgumentError("reply_delay_us must be in [0, 1000000]");
  }
  if (!(max_samples_per_packet >= 1 && max_samples_per_packet <= 255)) {
    return core::InvalidArgumentError("max_samples_per_packet must be in [1, 255]");
  }
  if (!(zero_angle_deg >= 0.0 && zero_angle_deg < 360.0)) {
    return core::InvalidArgumentError("zero_angle_deg must be in [0, 360)");
  }
  if (!(start_phase_deg >= 0.0 && start_phase_deg < 360.0)) {
    return core::InvalidArgumentError("start_phase_deg must be in [0, 360)");
  }
  if (!(std::abs(mount_yaw_rad) <= 2.0 * kPi)) {
    return core::InvalidArgumentError("mount_yaw_rad must be in [-2 pi, 2 pi]");
  }
  if (!(min_range_m > 0.0 && min_range_m < max_range_m && max_range_m <= 16.0)) {
    return core::InvalidArgumentError("need 0 < min_range_m < max_range_m <= 16");
  }
  if (!(range_sigma_floor_m >= 0.0 && range_sigma_floor_m <= 1.0)) {
    return core::InvalidArgumentError("range_sigma_floor_m must be in [0, 1]");
  }
  if (!(range_sigma_fraction >= 0.0 && range_sigma_fraction <= 0.2)) {
    return core::InvalidArgumentError("range_sigma_fraction must be in [0, 0.2]");
  }
  if (!(dropout_probability >= 0.0 && dropout_probability <= 1.0)) {
    return core::InvalidArgumentError("dropout_probability must be in [0, 1]");
  }
  if (max_chunk_bytes > 65536) {
    return core::InvalidArgumentError("max_chunk_bytes must be in [0, 65536]");
  }
  if (!LineCarries(scan_frequency_hz, *this)) {
    return core::InvalidArgumentError(
        "the line cannot carry the scan: raise baud_rate or max_samples_per_packet, or lower "
        "sample_rate_hz");
  }
  return core::Status::Ok();
}

X4Emitter::X4Emitter(const X4EmitterOptions& options) : options_(options), rng_(options.seed) {
  const core::Status status = options_.Validate();
  if (!status.ok()) {
    std::fprintf(stderr, "fatal: X4Emitter: %s\n", status.ToString().c_str());
    std::abort();
  }
  byte_time_us_ = static_cast<double>(options_.bits_per_byte) * 1e6 / options_.baud_rate;
  sample_period_us_ = 1e6 / options_.sample_rate_hz;
  step_deg_ = 360.0 * options_.scan_frequency_hz / options_.sample_rate_hz;
}

void X4Emitter::set_scan_frequency_hz(double hz) {
  if (!(hz > 0.0 && hz <= 15.0) || !LineCarries(hz, options_)) return;
  options_.scan_frequency_hz = hz;
  step_deg_ = 360.0 * hz / options_.sample_rate_hz;
}

core::TimeUs X4Emitter::next_sample_time_us() const {
  return std::llround(t0_us_ + static_cast<double>(next_index_) * sample_period_us_);
}

void X4Emitter::OnHostBytes(std::span<const std::uint8_t> bytes, core::TimeUs time_us,
                            std::vector<X4Chunk>* out) {
  for (const std::uint8_t b : bytes) {
    if (!command_sync_) {
      if (b == kX4CommandSync) {
        command_sync_ = true;
      } else {
        ++ignored_commands_;
      }
      continue;
    }
    if (b == kX4CommandSync) {  // A5 A5: the first was noise, this one may start a command
      ++ignored_commands_;
      continue;
    }
    command_sync_ = false;
    HandleCommand(b, time_us, out);
  }
}

void X4Emitter::HandleCommand(std::uint8_t command, core::TimeUs time_us,
                              std::vector<X4Chunk>* out) {
  const double reply_us = static_cast<double>(time_us + options_.reply_delay_us);
  const auto reply = [&](const X4ReplyHeader& header, std::span<const std::uint8_t> payload) {
    const auto h = EncodeX4ReplyHeader(header);
    std::vector<std::uint8_t> bytes(h.begin(), h.end());
    bytes.insert(bytes.end(), payload.begin(), payload.end());
    Send(bytes, reply_us, out);
  };
  switch (static_cast<X4Command>(command)) {
    case X4Command::kStop:
    case X4Command::kRestart:
      scanning_ = false;
      pending_.clear();
      return;
    case X4Command::kStartScan:
      if (scanning_) break;
      reply(X4ScanReplyHeader(), {});
      StartScan(line_free_us_);
      return;
    case X4Command::kDeviceInfo: {
      if (scanning_) break;
      const auto payload = EncodeX4DeviceInfo(options_.device_info);
      reply(X4DeviceInfoReplyHeader(), payload);
      return;
    }
    case X4Command::kHealth:
    case X4Command::kHealthSdk: {
      if (scanning_) break;
      const auto payload = EncodeX4Health(options_.health);
      reply(X4HealthReplyHeader(), payload);
      return;
    }
  }
  ++ignored_commands_;
}

void X4Emitter::StartScan(double start_us) {
  scanning_ = true;
  t0_us_ = start_us;
  next_index_ = 0;
  phase_deg_ = options_.start_phase_deg;
  next_starts_revolution_ = phase_deg_ == 0.0;
  pending_.clear();
}

void X4Emitter::Send(const std::vector<std::uint8_t>& bytes, double ready_us,
                     std::vector<X4Chunk>* out) {
  const double start_us = std::max(ready_us, line_free_us_);
  const std::size_t n = bytes.size();
  const std::size_t piece = options_.max_chunk_bytes == 0 ? n : options_.max_chunk_bytes;
  for (std::size_t begin = 0; begin < n; begin += piece) {
    const std::size_t end = std::min(n, begin + piece);
    if (out != nullptr) {
      X4Chunk& chunk = out->emplace_back();
      chunk.time_us = std::llround(start_us + static_cast<double>(end) * byte_time_us_);
      chunk.bytes.assign(bytes.begin() + static_cast<std::ptrdiff_t>(begin),
                         bytes.begin() + static_cast<std::ptrdiff_t>(end));
    }
  }
  line_free_us_ = start_us + static_cast<double>(n) * byte_time_us_;
}

double X4Emitter::MeasureRange(double raw_deg, const X4RangeFunction& range_at,
                               X4TruthSample* truth) {
  const auto returns = [&](double d_m) {
    return std::isfinite(d_m) && d_m >= options_.min_range_m && d_m <= options_.max_range_m;
  };
  // The beam direction depends on the range it sees (the correction): a fixed point, warm-started
  // from the previous sample; 4 steps settle to < 0.01 mm on smooth surfaces.
  double guess_mm = last_distance_mm_;
  double device_deg = raw_deg;
  double d_m = 0.0;
  bool hit = false;
  for (int i = 0; i < 4; ++i) {
    const double beam_deg = WrapX4Degrees(raw_deg + X4AngleCorrectionDeg(guess_mm));
    d_m = range_at(RobotAngleRad(options_.mount_yaw_rad, beam_deg));
    hit = returns(d_m);
    if (!hit) break;
    device_deg = beam_deg;
    const bool settled = std::abs(d_m * 1e3 - guess_mm) < 0.01;
    guess_mm = d_m * 1e3;
    if (settled) break;
  }
  double measured_m = 0.0;
  if (hit) {
    last_distance_mm_ = d_m * 1e3;
    const double sigma_m =
        std::max(options_.range_sigma_floor_m, options_.range_sigma_fraction * d_m);
    const double noisy_m = std::max(0.0, d_m + sigma_m * normal_(rng_));
    const bool dropped =
        options_.dropout_probability > 0.0 && uniform_(rng_) < options_.dropout_probability;
    if (!dropped) measured_m = std::max(0.25e-3, noisy_m);  // a return is never 0
  }
  if (!hit || measured_m == 0.0) device_deg = raw_deg;  // the parser applies no correction then
  if (truth != nullptr) {
    truth->device_angle_deg = device_deg;
    truth->angle_rad = RobotAngleRad(options_.mount_yaw_rad, device_deg);
    truth->true_range_m = d_m;
    truth->measured_range_m = X4DistanceMm(X4EncodeDistance(measured_m * 1e3)) * 1e-3;
  }
  return measured_m;
}

void X4Emitter::Advance(core::TimeUs until_us, const X4RangeFunction& range_at,
                        std::vector<X4Chunk>* out, std::vector<X4TruthSample>* truth) {
  if (!scanning_) return;
  const double until = static_cast<double>(until_us);
  while (true) {
    const double t_us = t0_us_ + static_cast<double>(next_index_) * sample_period_us_;
    if (t_us >= until) return;
    const bool starts = next_starts_revolution_;
    const double raw_deg = WrapX4Degrees(options_.zero_angle_deg + phase_deg_);
    X4TruthSample sample_truth;
    const double range_m = MeasureRange(raw_deg, range_at, &sample_truth);
    if (truth != nullptr) {
      sample_truth.time_us = std::llround(t_us);
      sample_truth.start_of_revolution = starts;
      truth->push_back(sample_truth);
    }
    phase_deg_ += step_deg_;
    next_starts_revolution_ = phase_deg_ >= 360.0;
    if (next_starts_revolution_) phase_deg_ -= 360.0;
    ++next_index_;

    const double ready_us = t_us + static_cast<double>(options_.measurement_to_send_us);
    pending_.push_back({raw_deg, X4EncodeDistance(range_m * 1e3)});
    if (starts) {
      EmitPacket(true, ready_us, out);
    } else if (pending_.size() >= static_cast<std::size_t>(options_.max_samples_per_packet) ||
               next_starts_revolution_) {
      EmitPacket(false, ready_us, out);
    }
  }
}

void X4Emitter::EmitPacket(bool zero, double ready_us, std::vector<X4Chunk>* out) {
  if (pending_.empty()) return;
  std::uint8_t ct = zero ? 1 : 0;
  if (zero && options_.report_frequency_in_ct) {
    const long tenths = std::clamp(std::lround(options_.scan_frequency_hz * 10.0), 0L, 127L);
    ct = static_cast<std::uint8_t>(ct | (tenths << 1));
  }
  std::vector<std::uint8_t> bytes;
  bytes.reserve(kX4PacketHeaderBytes + 2 * pending_.size());
  PutLe16(&bytes, kX4PacketHeader);
  bytes.push_back(ct);
  bytes.push_back(static_cast<std::uint8_t>(pending_.size()));
  PutLe16(&bytes, X4EncodeAngle(pending_.front().raw_angle_deg));
  PutLe16(&bytes, X4EncodeAngle(pending_.back().raw_angle_deg));
  PutLe16(&bytes, 0);  // CS, below
  for (const PendingSample& s : pending_) PutLe16(&bytes, s.distance);
  const std::uint16_t cs = X4CheckCode(bytes);
  bytes[8] = static_cast<std::uint8_t>(cs & 0xFFu);
  bytes[9] = static_cast<std::uint8_t>(cs >> 8);
  pending_.clear();
  Send(bytes, ready_us, out);
}

}  // namespace autopilot::drivers
