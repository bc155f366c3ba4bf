// Parse throughput of the three wire-protocol parsers (NMEA, YDLIDAR X4, Mega link), in one
// process on the same machine, so their figures compare. Prints p50/min/max MB/s over repeats.
// Not a test: usage `parse_bench [repeats = 9]`.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/drivers/link.hpp"
#include "autopilot/drivers/nmea.hpp"
#include "autopilot/drivers/ydlidar_x4.hpp"
#include "autopilot/drivers/ydlidar_x4_emitter.hpp"

namespace {

using namespace autopilot;

template <class F>
void Measure(const char* name, std::size_t bytes, int repeats, F&& run) {
  std::vector<double> mbps;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    run();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    mbps.push_back(static_cast<double>(bytes) / s / 1e6);
  }
  std::sort(mbps.begin(), mbps.end());
  std::printf("%-34s %8.1f MB input  p50 %7.1f MB/s  min %7.1f  max %7.1f\n", name,
              static_cast<double>(bytes) / 1e6, mbps[mbps.size() / 2], mbps.front(), mbps.back());
}

}  // namespace

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 9;

  // NMEA: the real NEO-M8N capture, repeated to ~8 MB.
  std::ifstream in(std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/gnss_neo_m8n/neo-m8n.log",
                   std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  const std::string capture = text.str();
  if (capture.empty()) {
    std::fprintf(stderr, "parse_bench: cannot read the NMEA capture\n");
    return 1;
  }
  std::string nmea;
  while (nmea.size() < 8'000'000) nmea += capture;

  // X4: 60 s of the emitter's scanning (~0.7 MB), repeated to ~8 MB.
  drivers::X4Emitter emitter;
  std::vector<drivers::X4Chunk> chunks;
  emitter.OnHostBytes(drivers::EncodeX4Command(drivers::X4Command::kStartScan), 0, &chunks);
  emitter.Advance(
      60'000'000, [](double a) { return 2.0 + std::abs(a); }, &chunks);
  std::vector<std::uint8_t> x4_once;
  for (const auto& c : chunks) x4_once.insert(x4_once.end(), c.bytes.begin(), c.bytes.end());
  std::vector<std::uint8_t> x4;
  while (x4.size() < 8'000'000) x4.insert(x4.end(), x4_once.begin(), x4_once.end());

  // Link: telemetry frames (what the host decodes at 100 Hz), ~8 MB.
  std::vector<std::uint8_t> frames;
  link::Telemetry t{};
  for (std::uint16_t seq = 0; frames.size() < 8'000'000; ++seq) {
    t.time_us = seq * 10'000u;
    t.accel_raw[2] = 8192;
    const auto f = drivers::EncodeLinkFrame(t, seq);
    frames.insert(frames.end(), f.begin(), f.end());
  }

  std::printf("parse_bench: %d repeats; inputs fed in 4 KiB chunks\n", repeats);
  constexpr std::size_t kChunk = 4096;
  Measure("nmea (parser + epoch assembler)", nmea.size(), repeats, [&] {
    drivers::NmeaParser p;
    std::vector<drivers::GnssFix> fixes;
    for (std::size_t i = 0; i < nmea.size(); i += kChunk) {
      p.Feed(std::string_view(nmea).substr(i, kChunk), static_cast<core::TimeUs>(i), &fixes);
      fixes.clear();
    }
  });
  Measure("ydlidar x4 (parser + scans)", x4.size(), repeats, [&] {
    drivers::X4PacketParser p;
    drivers::X4ScanAssembler a;
    std::vector<drivers::X4Packet> packets;
    std::vector<drivers::X4Scan> scans;
    for (std::size_t i = 0; i < x4.size(); i += kChunk) {
      const std::size_t n = std::min(kChunk, x4.size() - i);
      p.Feed(std::span(x4).subspan(i, n), static_cast<core::TimeUs>(i * 78), &packets);
      for (const auto& pk : packets) a.AddPacket(pk, &scans);
      packets.clear();
      scans.clear();
    }
  });
  Measure("mega link (COBS + CRC + decode)", frames.size(), repeats, [&] {
    drivers::LinkDecoder d;
    std::vector<drivers::LinkMessage> out;
    for (std::size_t i = 0; i < frames.size(); i += kChunk) {
      const std::size_t n = std::min(kChunk, frames.size() - i);
      d.Feed(std::span(frames).subspan(i, n), static_cast<core::TimeUs>(i), &out);
      out.clear();
    }
  });
  return 0;
}
