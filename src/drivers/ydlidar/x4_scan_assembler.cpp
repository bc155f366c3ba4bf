// X4ScanAssembler: packets -> revolutions from one zero packet to the next.

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "autopilot/drivers/ydlidar_x4.hpp"

namespace autopilot::drivers {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

core::Status X4ScanAssemblerOptions::Validate() const {
  if (!(std::abs(mount_yaw_rad) <= 2.0 * kPi)) {
    return core::InvalidArgumentError("mount_yaw_rad must be in [-2 pi, 2 pi]");
  }
  if (!(max_gap_deg > 0.0 && max_gap_deg <= 90.0)) {
    return core::InvalidArgumentError("max_gap_deg must be in (0, 90]");
  }
  if (!(max_samples_per_scan >= 16 && max_samples_per_scan <= 100'000)) {
    return core::InvalidArgumentError("max_samples_per_scan must be in [16, 100000]");
  }
  if (!(max_time_gap_us >= 1000 && max_time_gap_us <= 10 * core::kUsPerSecond)) {
    return core::InvalidArgumentError("max_time_gap_us must be in [1000, 10000000]");
  }
  return core::Status::Ok();
}

X4ScanAssembler::X4ScanAssembler(const X4ScanAssemblerOptions& options) : options_(options) {
  const core::Status status = options_.Validate();
  if (!status.ok()) {
    std::fprintf(stderr, "fatal: X4ScanAssembler: %s\n", status.ToString().c_str());
    std::abort();
  }
}

double X4ScanAssembler::RobotAngleRad(double device_angle_deg) const {
  // The X4 turns clockwise seen from above: negate to get REP 103's counter-clockwise angle.
  double a = options_.mount_yaw_rad - device_angle_deg * kPi / 180.0;
  a -= 2.0 * kPi * std::floor((a + kPi) / (2.0 * kPi));
  if (a >= kPi) a -= 2.0 * kPi;
  if (a < -kPi) a = -kPi;
  return a;
}

void X4ScanAssembler::Begin(bool at_zero, const X4Packet& packet, core::TimeUs zero_time_us) {
  current_ = X4Scan{};
  current_.started_at_zero = at_zero;
  current_.device_frequency_hz = at_zero ? packet.device_frequency_hz : 0.0;
  current_.samples.reserve(1024);
  zero_time_us_ = zero_time_us;
  swept_deg_ = 0.0;
  active_ = true;
}

void X4ScanAssembler::Close(bool at_zero, core::TimeUs next_zero_time_us,
                            std::vector<X4Scan>* scans) {
  active_ = false;
  if (current_.samples.empty()) return;
  current_.ended_at_zero = at_zero;
  if (current_.started_at_zero && at_zero && next_zero_time_us > zero_time_us_) {
    current_.scan_frequency_hz = 1e6 / static_cast<double>(next_zero_time_us - zero_time_us_);
    last_scan_frequency_hz_ = current_.scan_frequency_hz;
  }
  current_.complete = current_.started_at_zero && at_zero && current_.gaps == 0;
  current_.start_time_us = current_.samples.front().time_us;
  current_.end_time_us = current_.samples.back().time_us;
  if (!current_.started_at_zero && !options_.emit_partial_scans) {
    ++counters_.dropped_partial;
    return;
  }
  current_.sequence = next_sequence_++;
  ++counters_.scans;
  if (current_.complete) ++counters_.complete_scans;
  if (scans != nullptr) scans->push_back(std::move(current_));
  current_ = X4Scan{};
}

void X4ScanAssembler::Flush(std::vector<X4Scan>* scans) {
  if (active_) Close(false, 0, scans);
}

void X4ScanAssembler::AddPacket(const X4Packet& packet, std::vector<X4Scan>* scans) {
  if (packet.samples.empty()) return;
  const X4Sample& first = packet.samples.front();
  if (active_ && !current_.samples.empty() &&
      first.time_us - prev_time_us_ > options_.max_time_gap_us) {
    ++counters_.time_gaps;
    Close(false, 0, scans);
  }
  if (packet.start_of_revolution) {
    if (active_) {
      // Samples lost just before the zero packet belong to the revolution that ends here.
      if (!current_.samples.empty() &&
          WrapX4Degrees(first.raw_angle_deg - prev_raw_deg_) > options_.max_gap_deg) {
        ++current_.gaps;
        ++counters_.gaps;
      }
      Close(true, first.time_us, scans);
    }
    Begin(true, packet, first.time_us);
  } else if (!active_) {
    Begin(false, packet, first.time_us);
  }

  for (const X4Sample& s : packet.samples) {
    if (!current_.samples.empty()) {
      const double step_deg = WrapX4Degrees(s.raw_angle_deg - prev_raw_deg_);
      const bool backwards = step_deg > 180.0;
      if (backwards || step_deg > options_.max_gap_deg) {
        ++current_.gaps;
        ++counters_.gaps;
      }
      if (!backwards) swept_deg_ += step_deg;
      // A little over a full turn: the zero packet was lost (the margin absorbs encoder jitter).
      if (swept_deg_ >= 360.0 + options_.max_gap_deg) {
        ++counters_.missing_zero;
        Close(false, 0, scans);
        Begin(false, packet, s.time_us);
      } else if (current_.samples.size() >= options_.max_samples_per_scan) {
        ++counters_.overflows;
        Close(false, 0, scans);
        Begin(false, packet, s.time_us);
      }
    }
    current_.samples.push_back({RobotAngleRad(s.device_angle_deg), s.range_m, s.time_us});
    prev_raw_deg_ = s.raw_angle_deg;
    prev_time_us_ = s.time_us;
  }
}

}  // namespace autopilot::drivers
