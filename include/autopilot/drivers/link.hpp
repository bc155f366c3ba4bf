#pragma once
// Host side of the Mega link (firmware/link_protocol.h): an incremental decoder of the byte
// stream into typed messages, and frame encoding. Used by the robot's link driver, the
// simulator's built-in firmware model and `autopilot decode link`.
// Thread-safety: one decoder per stream, used by one thread.
// Edges: damaged frames (bad COBS, CRC, version, length, unknown type) are counted and skipped;
// the decoder resynchronises at the next 0x00; an over-long run without 0x00 is discarded.

#include <cstdint>
#include <span>
#include <variant>
#include <vector>

#include "autopilot/core/time.hpp"
#include "firmware/link_protocol.h"

namespace autopilot::drivers {

using LinkPayload = std::variant<link::Hello, link::Telemetry, link::DriveCommand, link::ClearLatch,
                                 link::SetCalibration, link::SetConfig>;

struct LinkMessage {
  std::uint8_t type = 0;
  std::uint16_t seq = 0;
  core::TimeUs receive_time_us = 0;  // of the chunk holding the frame's delimiter
  LinkPayload payload;
};

struct LinkCounters {
  std::int64_t bytes = 0;
  std::int64_t frames = 0;  // decoded and accepted
  std::int64_t bad_cobs = 0;
  std::int64_t bad_crc = 0;
  std::int64_t bad_version = 0;
  std::int64_t bad_length = 0;  // too short, or a body that does not match its type
  std::int64_t unknown_type = 0;
  std::int64_t oversize = 0;       // runs longer than a frame without a delimiter
  std::int64_t seq_gaps = 0;       // frames missing between two accepted ones (per direction)
  std::int64_t skipped_bytes = 0;  // bytes of rejected frames
};

class LinkDecoder {
 public:
  // Appends every message completed by `bytes` to `out`.
  void Feed(std::span<const std::uint8_t> bytes, core::TimeUs receive_time_us,
            std::vector<LinkMessage>* out);
  const LinkCounters& counters() const { return counters_; }

 private:
  void EndOfFrame(core::TimeUs receive_time_us, std::vector<LinkMessage>* out);

  std::uint8_t frame_[link::kMaxFrame] = {};
  std::size_t size_ = 0;
  bool overflow_ = false;
  bool have_seq_ = false;
  std::uint16_t last_seq_ = 0;
  LinkCounters counters_;
};

// One whole frame (with its delimiter) for `message`.
template <class Message>
std::vector<std::uint8_t> EncodeLinkFrame(const Message& message, std::uint16_t seq) {
  std::vector<std::uint8_t> out(link::kMaxFrame);
  out.resize(link::EncodeFrame(message, seq, out.data()));
  return out;
}

}  // namespace autopilot::drivers
