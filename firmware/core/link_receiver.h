// The firmware's end of the host link: bytes from Serial0 -> checked, fresh host messages
// (firmware/link_protocol.h framing: COBS, CRC-16, version, sequence number).
// Units: time in microseconds of the firmware clock (uint32, wraps; differences only).
// Thread-safety: one owner (the main loop); the UART ISR only fills a ring buffer.
// Edges: every damaged frame (bad COBS, too short, bad CRC, other version, a body that does
// not match its type, an unknown type, a run longer than kMaxFrame without 0x00) is counted and
// skipped, and the receiver resynchronises at the next 0x00. A frame whose seq is not newer than
// the last accepted one (same seq = replay; up to 32767 behind = old) is rejected and counted.
// After resync_silence_us without an accepted frame any seq is accepted again (the host
// restarted its counter); that silence is longer than the longest failsafe timeout, so the
// firmware is already in FAILSAFE by then. Fixed buffers, no allocation.
#ifndef AUTOPILOT_FIRMWARE_CORE_LINK_RECEIVER_H_
#define AUTOPILOT_FIRMWARE_CORE_LINK_RECEIVER_H_

#include <stddef.h>
#include <stdint.h>

#include "firmware/link_protocol.h"

namespace autopilot {
namespace firmware {

struct LinkRxCounters {
  uint16_t frames = 0;  // accepted
  uint16_t bad_cobs = 0;
  uint16_t too_short = 0;
  uint16_t bad_crc = 0;
  uint16_t bad_version = 0;
  uint16_t bad_length = 0;  // body size does not match its type
  uint16_t unknown_type = 0;
  uint16_t oversize = 0;   // runs longer than a frame without a delimiter
  uint16_t stale_seq = 0;  // replayed or older than the last accepted frame
  // Every rejected frame, saturating at 65535 (link::Telemetry::rx_bad_frames).
  uint16_t Rejected() const;
};

// One accepted host -> firmware message; `type` says which member is set.
struct HostMessage {
  uint8_t type = 0;
  uint16_t seq = 0;
  link::DriveCommand drive{0, 0, 0};
  link::ClearLatch clear{0};
  link::SetCalibration calibration{0, 0, 0, 0, 0};
  link::SetConfig config{0, 0};
};

struct LinkReceiverOptions {
  // Silence after which any seq is accepted, us; [1 s, 60 s]: >= the longest failsafe timeout.
  uint32_t resync_silence_us = 1000000;
  const char* Validate() const;
};

class LinkReceiver {
 public:
  explicit LinkReceiver(const LinkReceiverOptions& options) : options_(options) {}

  // Feeds one received byte at `now_us`. True when it completed an accepted message, which
  // message() then holds until the next Feed.
  bool Feed(uint8_t byte, uint32_t now_us);
  const HostMessage& message() const { return message_; }
  const LinkRxCounters& counters() const { return counters_; }
  // Counts a message rejected after decoding (e.g. an invalid calibration) as stale/bad.
  void CountRejectedValue() { Bump(&counters_.bad_length); }

 private:
  bool EndOfFrame(uint32_t now_us);
  static void Bump(uint16_t* counter);

  LinkReceiverOptions options_;
  uint8_t frame_[link::kMaxFrame] = {};
  size_t size_ = 0;
  bool overflow_ = false;
  bool have_seq_ = false;
  uint16_t last_seq_ = 0;
  uint32_t last_accept_us_ = 0;
  HostMessage message_;
  LinkRxCounters counters_;
};

}  // namespace firmware
}  // namespace autopilot

#endif  // AUTOPILOT_FIRMWARE_CORE_LINK_RECEIVER_H_
