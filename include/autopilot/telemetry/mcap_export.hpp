#pragma once
// An LCM log as an MCAP file that Foxglove, Lichtblick and PlotJuggler open directly: every event
// of a type the project defines becomes a JSON message (message encoding "json") on a topic of
// the LCM channel's name, with the type's JSON Schema (schema encoding "jsonschema", named by the
// LCM type, e.g. autopilot.scan_t); byte arrays are base64, as Foxglove's schemas carry bytes.
// An event whose type is unknown or whose bytes do not decode is kept as it was (message
// encoding "lcm", no schema) and counted, so the MCAP holds every event of the log.
// Log and publish times are the LCM event's timestamp in ns (the log's clock: virtual in sim).
// With foxglove (the default), the topics of FoxgloveView (/gnss, /tf, /scan, /costmap, ...) are
// added beside them in Foxglove's well-known schemas, so its panels work with no setup.
//
// Thread safety: none needed (one call, two files). Edges: NotFound when the log cannot be opened
// or the output created; a log cut short ends the export at its last whole event.

#include <cstdint>
#include <map>
#include <string>

#include "autopilot/core/status.hpp"
#include "autopilot/telemetry/foxglove_view.hpp"
#include "autopilot/telemetry/mcap_writer.hpp"

namespace autopilot::telemetry {

struct McapExportStats {
  std::uint64_t events = 0;       // events read from the LCM log
  std::uint64_t json = 0;         // written as JSON
  std::uint64_t raw = 0;          // written as they were (unknown type or not decodable)
  std::map<std::string, std::uint64_t> per_channel;  // events by LCM channel
  std::string first_raw_reason;   // why the first raw one could not be decoded
  std::uint64_t foxglove = 0;     // messages added in Foxglove's schemas
};

struct McapExportOptions {
  McapWriter::Options writer;
  bool foxglove = true;  // add FoxgloveView's topics
  FoxgloveView::Options view;  // the robot's box and sensor mounts
};

core::StatusOr<McapExportStats> ExportMcap(const std::string& lcm_log_path,
                                           const std::string& mcap_path,
                                           const McapExportOptions& options = {});

}  // namespace autopilot::telemetry
