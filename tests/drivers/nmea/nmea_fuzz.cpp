// libFuzzer target: arbitrary bytes, split into arbitrary chunks, through the framer, the
// sentence decoders and the epoch assembler; every emitted fix is re-encoded and must parse back
// cleanly. Invariants checked: counters add up, memory stays bounded, nothing crashes.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "autopilot/drivers/nmea.hpp"
#include "autopilot/drivers/nmea_encoder.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using autopilot::drivers::GnssFix;
  using autopilot::drivers::NmeaParser;
  using autopilot::drivers::NmeaParserOptions;
  if (size == 0) return 0;
  // The first byte picks the chunking and the options, the rest is the stream.
  const std::uint8_t control = data[0];
  const std::string_view stream(reinterpret_cast<const char*>(data + 1), size - 1);
  NmeaParserOptions options;
  options.require_checksum = (control & 0x80) == 0;
  options.max_satellites = (control & 0x40) != 0 ? 4 : 64;
  options.epoch_end_sentence = (control & 0x20) != 0 ? "" : "GLL";
  const std::size_t chunk = 1 + (control & 0x1F);
  NmeaParser parser(options);
  std::vector<GnssFix> fixes;
  autopilot::core::TimeUs t = 0;
  for (std::size_t pos = 0; pos < stream.size(); pos += chunk) {
    parser.Feed(stream.substr(pos, chunk), t, &fixes);
    t += 1000;
    parser.Poll(t, &fixes);
  }
  parser.Flush(&fixes);
  const auto& c = parser.counters();
  if (c.bytes != stream.size() || c.skipped_bytes > c.bytes || c.fixes != fixes.size()) {
    __builtin_trap();
  }
  for (const GnssFix& fix : fixes) {
    if (fix.satellites.size() > static_cast<std::size_t>(options.max_satellites)) __builtin_trap();
    std::string bytes;
    autopilot::drivers::EncodeNmeaEpoch(fix, {}, &bytes);
    NmeaParser again;
    std::vector<GnssFix> back;
    again.Feed(bytes, 0, &back);
    again.Flush(&back);
    const auto& a = again.counters();
    if (a.malformed != 0 || a.bad_checksum != 0 || a.skipped_bytes != 0 || a.overlong != 0 ||
        back.size() != 1) {
      __builtin_trap();
    }
  }
  return 0;
}
