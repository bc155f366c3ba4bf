// Throughput figures (no ctest): X4 parse MB/s (parser alone and parser + assembler) on the
// simulator's bytes, and the emitter's speed in simulated seconds per wall second.
// Usage: ydlidar_x4_bench [simulated seconds, default 60]

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "autopilot/drivers/ydlidar_x4.hpp"
#include "autopilot/drivers/ydlidar_x4_emitter.hpp"

namespace {

using autopilot::drivers::EncodeX4Command;
using autopilot::drivers::X4Chunk;
using autopilot::drivers::X4Command;
using autopilot::drivers::X4Emitter;
using autopilot::drivers::X4Packet;
using autopilot::drivers::X4PacketParser;
using autopilot::drivers::X4Scan;
using autopilot::drivers::X4ScanAssembler;

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  const double sim_s = argc > 1 ? std::atof(argv[1]) : 60.0;
  if (!(sim_s > 0.0 && sim_s <= 3600.0)) {
    std::fprintf(stderr, "usage: %s [simulated seconds in (0, 3600]]\n", argv[0]);
    return 2;
  }
  X4Emitter emitter;
  std::vector<X4Chunk> chunks;
  emitter.OnHostBytes(EncodeX4Command(X4Command::kStartScan), 0, &chunks);
  const auto room = [](double a) { return 2.0 + std::cos(3.0 * a); };
  auto t0 = std::chrono::steady_clock::now();
  const auto until_us = static_cast<std::int64_t>(sim_s * 1e6);
  for (std::int64_t t = 0; t <= until_us; t += 10'000) emitter.Advance(t, room, &chunks);
  const double emit_s = SecondsSince(t0);
  std::size_t bytes = 0;
  for (const auto& c : chunks) bytes += c.bytes.size();

  const int repeats = 5;
  std::size_t packets_seen = 0, scans_seen = 0;
  t0 = std::chrono::steady_clock::now();
  for (int r = 0; r < repeats; ++r) {
    X4PacketParser parser;
    std::vector<X4Packet> packets;
    for (const auto& c : chunks) {
      parser.Feed(c.bytes, c.time_us, &packets);
      packets_seen += packets.size();
      packets.clear();
    }
  }
  const double parse_s = SecondsSince(t0);
  t0 = std::chrono::steady_clock::now();
  for (int r = 0; r < repeats; ++r) {
    X4PacketParser parser;
    X4ScanAssembler assembler;
    std::vector<X4Packet> packets;
    std::vector<X4Scan> scans;
    for (const auto& c : chunks) {
      parser.Feed(c.bytes, c.time_us, &packets);
      for (const auto& p : packets) assembler.AddPacket(p, &scans);
      packets.clear();
      scans_seen += scans.size();
      scans.clear();
    }
  }
  const double assemble_s = SecondsSince(t0);
  const double mb = static_cast<double>(bytes) * repeats / 1e6;
  std::printf("x4 stream: %.0f s simulated, %zu bytes, %zu chunks (one per packet)\n", sim_s, bytes,
              chunks.size());
  std::printf("emitter: %.1f simulated s per wall s\n", sim_s / emit_s);
  std::printf("parser: %.1f MB/s (%zu packets)\n", mb / parse_s, packets_seen / repeats);
  std::printf("parser + assembler: %.1f MB/s (%zu scans)\n", mb / assemble_s, scans_seen / repeats);
  return 0;
}
