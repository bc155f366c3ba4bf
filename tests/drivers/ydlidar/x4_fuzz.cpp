// libFuzzer target: arbitrary bytes, cut into arbitrary reads, through X4PacketParser and
// X4ScanAssembler. Traps when an invariant of the headers breaks (not only on crashes).
// Input: byte 0 picks the read pattern and options, the rest is the serial stream.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <span>
#include <vector>

#include "autopilot/drivers/ydlidar_x4.hpp"

namespace {

using autopilot::drivers::DecodeX4DeviceInfo;
using autopilot::drivers::DecodeX4Health;
using autopilot::drivers::X4Packet;
using autopilot::drivers::X4PacketParser;
using autopilot::drivers::X4ParserOptions;
using autopilot::drivers::X4Reply;
using autopilot::drivers::X4Scan;
using autopilot::drivers::X4ScanAssembler;
using autopilot::drivers::X4ScanAssemblerOptions;

void Check(bool ok) {
  if (!ok) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t mode = data[0];
  const std::span<const std::uint8_t> stream(data + 1, size - 1);

  X4ParserOptions po;
  po.max_samples_per_packet = (mode & 1) != 0 ? 255 : 128;
  po.measurement_to_send_us = (mode & 2) != 0 ? 500 : 0;
  X4ScanAssemblerOptions ao;
  ao.max_samples_per_scan = (mode & 4) != 0 ? 16 : 4000;
  ao.emit_partial_scans = (mode & 8) == 0;
  ao.mount_yaw_rad = (mode & 16) != 0 ? -1.0 : 0.0;
  X4PacketParser parser(po);
  X4ScanAssembler assembler(ao);

  std::vector<X4Packet> packets;
  std::vector<X4Reply> replies;
  std::vector<X4Scan> scans;
  std::uint32_t lcg = mode * 2654435761u + 1u;
  std::int64_t t_us = 1'000'000;
  std::int64_t last_sample_us = INT64_MIN;
  std::size_t fed = 0;
  const auto check_and_assemble = [&]() {
    for (const X4Packet& p : packets) {
      Check(!p.samples.empty() && p.samples.size() <= 255);
      for (const auto& s : p.samples) {
        Check(s.time_us > last_sample_us);  // strictly increasing across packets
        last_sample_us = s.time_us;
        Check(s.range_m >= 0.0 && s.range_m <= 65535.0 / 4000.0);
        Check(s.device_angle_deg >= 0.0 && s.device_angle_deg < 360.0);
        Check(s.raw_angle_deg >= 0.0 && s.raw_angle_deg < 360.0);
      }
      assembler.AddPacket(p, &scans);
    }
    packets.clear();
    for (const X4Reply& r : replies) {
      (void)DecodeX4DeviceInfo(r.payload);
      (void)DecodeX4Health(r.payload);
    }
    replies.clear();
    for (const X4Scan& s : scans) {
      Check(!s.samples.empty() && s.samples.size() <= ao.max_samples_per_scan);
      Check(s.start_time_us <= s.end_time_us);
      Check(!s.complete || (s.started_at_zero && s.ended_at_zero && s.gaps == 0));
      Check(std::isfinite(s.scan_frequency_hz) && s.scan_frequency_hz >= 0.0);
      for (const auto& x : s.samples) {
        Check(x.angle_rad >= -std::numbers::pi && x.angle_rad < std::numbers::pi);
      }
    }
    scans.clear();
  };
  std::size_t pos = 0;
  while (pos < stream.size()) {
    lcg = lcg * 1664525u + 1013904223u;
    const std::size_t n = std::min<std::size_t>(stream.size() - pos, 1 + (lcg >> 24) % 96);
    t_us += static_cast<std::int64_t>(n) * 78 + ((lcg >> 8) % 4 == 0 ? 20'000 : 0);
    parser.Feed(stream.subspan(pos, n), t_us, &packets, &replies);
    pos += n;
    fed += n;
    Check(parser.buffered_bytes() <= autopilot::drivers::kX4MaxPacketBytes);
    Check(parser.counters().bytes == fed);
    check_and_assemble();
  }
  parser.Flush(&packets);
  check_and_assemble();
  assembler.Flush(&scans);
  check_and_assemble();
  const auto& c = parser.counters();
  Check(c.skipped_bytes <= c.bytes);
  Check(c.resyncs <= c.skipped_bytes);
  Check(c.zero_packets <= c.packets);
  return 0;
}
