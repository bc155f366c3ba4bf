#pragma once
// `autopilot decode link FILE`: runs a raw capture of the Mega link (either direction) through
// the real decoder and prints one JSON line per frame, then the counters:
// "frames=<n> bad_crc=<n> bad_cobs=<n> bad_length=<n> bad_version=<n> unknown_type=<n>
//  oversize=<n> seq_gaps=<n> skipped_bytes=<n>".
// Thread-safety: reentrant. Edges: empty input prints only the counters line.

#include <iosfwd>
#include <string>

#include "autopilot/drivers/link.hpp"

namespace autopilot::drivers {

const char* FirmwareStateName(std::uint8_t state);
std::string LinkMessageToJson(const LinkMessage& message);
int DecodeLink(std::istream& in, std::ostream& out);

}  // namespace autopilot::drivers
