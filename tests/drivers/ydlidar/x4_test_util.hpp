#pragma once
// Packets built by hand from the spec's layout, independently of the emitter.

#include <cstdint>
#include <vector>

namespace autopilot::drivers::x4_test {

using Bytes = std::vector<std::uint8_t>;

inline void PutLe16(Bytes* b, std::uint16_t v) {
  b->push_back(static_cast<std::uint8_t>(v & 0xFF));
  b->push_back(static_cast<std::uint8_t>(v >> 8));
}

// PH CT LSN FSA LSA CS S1..Sn with CS = PH ^ FSA ^ S1 ^ ... ^ Sn ^ (LSN * 256 + CT) ^ LSA.
inline Bytes MakePacket(std::uint8_t ct, std::uint16_t fsa, std::uint16_t lsa,
                        const std::vector<std::uint16_t>& samples) {
  std::uint16_t cs = static_cast<std::uint16_t>(0x55AA ^ fsa ^ lsa ^ ((samples.size() << 8) | ct));
  for (const std::uint16_t s : samples) cs = static_cast<std::uint16_t>(cs ^ s);
  Bytes b;
  PutLe16(&b, 0x55AA);
  b.push_back(ct);
  b.push_back(static_cast<std::uint8_t>(samples.size()));
  PutLe16(&b, fsa);
  PutLe16(&b, lsa);
  PutLe16(&b, cs);
  for (const std::uint16_t s : samples) PutLe16(&b, s);
  return b;
}

// The angle field for `deg` (multiple of 1/64 expected): (deg * 64) << 1 | 1.
inline std::uint16_t AngleField(double deg) {
  return static_cast<std::uint16_t>((static_cast<unsigned>(deg * 64.0 + 0.5) << 1) | 1u);
}

}  // namespace autopilot::drivers::x4_test
