#pragma once
// `autopilot decode nmea FILE`: runs a raw NMEA capture through the real parser and prints one
// JSON line per fix epoch, then the parser's counters, for field debugging.
// Output per epoch (each key only when the epoch carried it): time (ISO-8601 UTC with
// milliseconds, only when the date is known), lat_deg, lon_deg (9 decimals), alt_msl_m (4),
// quality, sats, hdop (2), speed_mps (3), course_deg (4) - gpsd's precisions; last line
// "sentences=<n> fixes=<n> bad_checksum=<n> skipped_bytes=<n>".
// Thread-safety: reentrant (no shared state). Edges: empty input prints only the counters line;
// garbage is counted, never fatal.

#include <iosfwd>
#include <string>

#include "autopilot/drivers/nmea.hpp"

namespace autopilot::drivers {

// "2015-03-18T17:19:26.000Z" (milliseconds, truncated).
std::string FormatIsoUtc(core::TimeUs unix_time_us);

// One JSON object (no newline) for a fix, with the keys listed above.
std::string FixToJson(const GnssFix& fix);

// Reads `in` to its end. Returns 0, or 1 when `options` is invalid or reading failed (with a
// reason on `out`'s last line).
int DecodeNmea(std::istream& in, std::ostream& out, const NmeaParserOptions& options = {});

}  // namespace autopilot::drivers
