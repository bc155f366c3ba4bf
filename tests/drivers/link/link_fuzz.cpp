// libFuzzer: arbitrary bytes, in arbitrary chunks, through the link decoder.
#include <cstddef>
#include <cstdint>

#include "autopilot/drivers/link.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  autopilot::drivers::LinkDecoder d;
  std::vector<autopilot::drivers::LinkMessage> out;
  std::size_t i = 0;
  while (i < size) {
    const std::size_t chunk = 1 + (data[i] % 37);
    const std::size_t n = chunk < size - i ? chunk : size - i;
    d.Feed(std::span(data + i, n), static_cast<std::int64_t>(i), &out);
    i += n;
  }
  const auto& k = d.counters();
  if (k.bytes != static_cast<std::int64_t>(size)) __builtin_trap();
  return 0;
}
