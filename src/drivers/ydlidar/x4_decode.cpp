#include <cstdio>
#include <istream>
#include <ostream>
#include <vector>

#include "autopilot/drivers/ydlidar_decode.hpp"
#include "autopilot/drivers/ydlidar_x4.hpp"

namespace autopilot::drivers {

namespace {

void PrintScan(const X4Scan& s, std::ostream& out) {
  std::size_t returns = 0;
  double min_m = 0.0;
  double max_m = 0.0;
  for (const auto& smp : s.samples) {
    if (smp.range_m <= 0.0) continue;
    min_m = returns == 0 ? smp.range_m : std::min(min_m, smp.range_m);
    max_m = std::max(max_m, smp.range_m);
    ++returns;
  }
  char line[320];
  std::snprintf(
      line, sizeof(line),
      "{\"seq\":%llu,\"start_us\":%lld,\"end_us\":%lld,\"samples\":%zu,\"returns\":%zu,"
      "\"min_range_m\":%.4f,\"max_range_m\":%.4f,\"scan_frequency_hz\":%.3f,\"complete\":%s,"
      "\"gaps\":%d}",
      static_cast<unsigned long long>(s.sequence), static_cast<long long>(s.start_time_us),
      static_cast<long long>(s.end_time_us), s.samples.size(), returns, min_m, max_m,
      s.scan_frequency_hz, s.complete ? "true" : "false", s.gaps);
  out << line << "\n";
}

}  // namespace

int DecodeYdlidar(std::istream& in, std::ostream& out) {
  X4PacketParser parser;
  X4ScanAssembler assembler;
  std::vector<X4Packet> packets;
  std::vector<X4Scan> scans;
  // Arrival times as the line delivers the bytes: 10 bits a byte at 128000 baud.
  const double byte_us = 1e6 * kX4BitsPerByte / kX4BaudRate;
  double fed = 0.0;
  char buf[512];
  const auto emit = [&] {
    for (const auto& p : packets) assembler.AddPacket(p, &scans);
    packets.clear();
    for (const auto& s : scans) PrintScan(s, out);
    scans.clear();
  };
  while (in.read(buf, sizeof(buf)) || in.gcount() > 0) {
    const auto n = static_cast<std::size_t>(in.gcount());
    fed += static_cast<double>(n);
    parser.Feed(std::span(reinterpret_cast<const std::uint8_t*>(buf), n),
                static_cast<core::TimeUs>(fed * byte_us), &packets);
    emit();
  }
  parser.Flush(&packets);
  emit();
  assembler.Flush(&scans);
  emit();
  const auto& k = parser.counters();
  const auto& a = assembler.counters();
  out << "bytes=" << k.bytes << " packets=" << k.packets << " scans=" << a.scans
      << " complete_scans=" << a.complete_scans << " bad_checksum=" << k.bad_checksum
      << " resyncs=" << k.resyncs << " skipped_bytes=" << k.skipped_bytes << "\n";
  return 0;
}

}  // namespace autopilot::drivers
