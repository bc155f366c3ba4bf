// Parse throughput of the NMEA parser: the NEO-M8N capture repeated to ~16 MB, fed in 4 KiB
// chunks (a serial driver's read size), 9 runs; prints the median MB/s. Not a ctest.
// Usage: nmea_bench [capture]  (default: tests/data/gnss_neo_m8n/neo-m8n.log)

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/drivers/nmea.hpp"

int main(int argc, char** argv) {
  const std::string path =
      argc > 1 ? argv[1]
               : std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/gnss_neo_m8n/neo-m8n.log";
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string capture = ss.str();
  if (capture.empty()) {
    std::fprintf(stderr, "cannot read %s\n", path.c_str());
    return 1;
  }
  std::string stream;
  while (stream.size() < (16u << 20)) stream += capture;
  constexpr std::size_t kChunk = 4096;
  std::vector<double> mbps;
  std::uint64_t fixes_total = 0;
  for (int run = 0; run < 9; ++run) {
    autopilot::drivers::NmeaParser parser;
    std::vector<autopilot::drivers::GnssFix> fixes;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t pos = 0; pos < stream.size(); pos += kChunk) {
      parser.Feed(std::string_view(stream).substr(pos, kChunk), 0, &fixes);
      fixes_total += fixes.size();
      fixes.clear();
    }
    parser.Flush(&fixes);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    mbps.push_back(static_cast<double>(stream.size()) / 1e6 / s);
  }
  std::sort(mbps.begin(), mbps.end());
  std::printf("nmea parse: %.1f MB/s p50 (min %.1f, max %.1f) over %zu bytes, %llu fixes\n",
              mbps[mbps.size() / 2], mbps.front(), mbps.back(), stream.size(),
              static_cast<unsigned long long>(fixes_total));
  return 0;
}
