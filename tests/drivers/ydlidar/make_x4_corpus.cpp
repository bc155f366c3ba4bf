// Writes the X4 fuzzer's seed corpus (tests/drivers/ydlidar/corpus/): a mode byte, then bytes as
// the simulated X4 sends them, with the spec's packets and some damage.
// Usage: ydlidar_x4_make_corpus <output folder>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "autopilot/drivers/ydlidar_x4.hpp"
#include "autopilot/drivers/ydlidar_x4_emitter.hpp"

namespace {

using autopilot::drivers::EncodeX4Command;
using autopilot::drivers::X4Chunk;
using autopilot::drivers::X4Command;
using autopilot::drivers::X4Emitter;
using autopilot::drivers::X4EmitterOptions;
using Bytes = std::vector<std::uint8_t>;

double Room(double a) { return 1.5 + std::cos(a) * std::cos(a) * 2.0 + (a > 2.0 ? 9.0 : 0.0); }

Bytes Stream(const X4EmitterOptions& o, std::int64_t duration_us, bool with_info) {
  X4Emitter emitter(o);
  std::vector<X4Chunk> chunks;
  if (with_info) {
    emitter.OnHostBytes(EncodeX4Command(X4Command::kDeviceInfo), 0, &chunks);
    emitter.OnHostBytes(EncodeX4Command(X4Command::kHealth), 10'000, &chunks);
  }
  emitter.OnHostBytes(EncodeX4Command(X4Command::kStartScan), 20'000, &chunks);
  emitter.Advance(20'000 + duration_us, Room, &chunks);
  Bytes out;
  for (const auto& c : chunks) out.insert(out.end(), c.bytes.begin(), c.bytes.end());
  return out;
}

bool Write(const std::string& path, std::uint8_t mode, const Bytes& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return false;
  std::fputc(mode, f);
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  return std::fclose(f) == 0 && ok;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <output folder>\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  bool ok = true;
  // The spec's zero packet and a packet with its "28 E5 6F BD 79" header.
  Bytes spec = {0xAA, 0x55, 0x01, 0x01, 0x53, 0xAE, 0x53, 0xAE, 0xAB, 0x54, 0x00, 0x00};
  ok &= Write(dir + "/spec_zero_packet", 0, spec);

  X4EmitterOptions o;
  ok &= Write(dir + "/scan_160ms", 0, Stream(o, 160'000, false));
  o.report_frequency_in_ct = true;
  o.zero_angle_deg = 348.640625;
  o.dropout_probability = 0.2;
  ok &= Write(dir + "/info_health_scan_ct_freq", 1, Stream(o, 60'000, true));

  Bytes damaged = Stream(X4EmitterOptions{}, 150'000, false);
  for (std::size_t i = 40; i < damaged.size(); i += 97) damaged[i] ^= 0x5A;  // flipped bytes
  damaged.erase(damaged.begin() + 300, damaged.begin() + 350);               // a cut
  const Bytes garbage = {0xAA, 0x55, 0x00, 0x80, 0xA5, 0x5A, 0x14, 0x00, 0x00, 0x00, 0x04, 0xAA};
  damaged.insert(damaged.begin() + 700, garbage.begin(), garbage.end());
  ok &= Write(dir + "/damaged_scan", 4, damaged);
  if (!ok) {
    std::fprintf(stderr, "could not write the corpus to %s\n", dir.c_str());
    return 1;
  }
  return 0;
}
