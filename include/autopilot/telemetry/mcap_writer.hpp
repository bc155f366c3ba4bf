#pragma once
// An MCAP writer (the published MCAP format specification, major version 0): messages go into
// chunks (zstd-compressed or not) with a message index per channel after each chunk; the summary
// holds every schema and channel, the statistics and the chunk indexes, with summary offsets, so
// a reader opens a long log by its footer without scanning it. CRCs are written for each chunk,
// the data section and the summary.
//
// Times are nanoseconds on whatever clock the caller uses (the LCM log's microseconds x 1000).
// Schemas and channels are written into the chunk stream before their first use and repeated in
// the summary.
//
// Thread safety: none; one writer per file. Edges: Open() fails for a path it cannot create;
// Write() refuses an unknown channel id; an I/O error is returned by the call that meets it and
// by Close(). Close() is idempotent; the destructor closes an open writer (ignoring errors).

#include <cstdint>
#include <fstream>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::telemetry {

class McapWriter {
 public:
  struct Options {
    std::string profile;                 // "" (no well-known profile)
    std::string library = "autopilot";   // the writer's name, for debugging
    std::string compression = "zstd";    // or "" (none)
    std::size_t chunk_size = 1U << 20;   // uncompressed bytes a chunk collects before it is written
  };

  static core::StatusOr<McapWriter> Open(const std::string& path, const Options& options);
  McapWriter(McapWriter&&) noexcept;
  McapWriter& operator=(McapWriter&&) noexcept;
  ~McapWriter();

  // Ids start at 1 (0 is "no schema").
  std::uint16_t AddSchema(const std::string& name, const std::string& encoding,
                          const std::string& data);
  std::uint16_t AddChannel(std::uint16_t schema_id, const std::string& topic,
                           const std::string& message_encoding,
                           const std::map<std::string, std::string>& metadata = {});
  core::Status Write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns,
                     std::uint64_t publish_time_ns, std::span<const std::uint8_t> data);
  core::Status Close();

  std::uint64_t message_count() const;

 private:
  struct State;
  explicit McapWriter(std::unique_ptr<State> state);
  std::unique_ptr<State> s_;
};

}  // namespace autopilot::telemetry
