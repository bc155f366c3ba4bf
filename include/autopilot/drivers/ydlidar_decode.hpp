#pragma once
// `autopilot decode ydlidar FILE`: runs a raw X4 byte capture through the real parser and scan
// assembler (bytes timed as they arrive on the 128000-baud line from t = 0) and prints one JSON
// line per scan, then the counters:
// "bytes=<n> packets=<n> scans=<n> complete_scans=<n> bad_checksum=<n> resyncs=<n>
// skipped_bytes=<n>". Thread-safety: reentrant. Edges: empty input prints only the counters line.

#include <iosfwd>

namespace autopilot::drivers {

int DecodeYdlidar(std::istream& in, std::ostream& out);

}  // namespace autopilot::drivers
