#include "firmware/core/link_receiver.h"

namespace autopilot {
namespace firmware {

uint16_t LinkRxCounters::Rejected() const {
  const uint32_t sum = static_cast<uint32_t>(bad_cobs) + too_short + bad_crc + bad_version +
                       bad_length + unknown_type + oversize + stale_seq;
  return sum > 0xffffu ? static_cast<uint16_t>(0xffff) : static_cast<uint16_t>(sum);
}

const char* LinkReceiverOptions::Validate() const {
  if (resync_silence_us < 1000000u || resync_silence_us > 60000000u) {
    return "resync_silence_us must be in [1e6, 6e7]";
  }
  return nullptr;
}

void LinkReceiver::Bump(uint16_t* counter) {
  if (*counter != 0xffff) ++*counter;
}

bool LinkReceiver::Feed(uint8_t byte, uint32_t now_us) {
  if (byte == 0) return EndOfFrame(now_us);
  if (size_ >= sizeof(frame_)) {
    if (!overflow_) Bump(&counters_.oversize);
    overflow_ = true;
    return false;
  }
  frame_[size_++] = byte;
  return false;
}

bool LinkReceiver::EndOfFrame(uint32_t now_us) {
  const size_t n = size_;
  const bool overflowed = overflow_;
  size_ = 0;
  overflow_ = false;
  if (overflowed || n == 0) return false;  // an empty frame is the host's resync marker
  uint8_t scratch[link::kMaxPayload + link::kCrcSize];
  link::FrameView view{0, 0, nullptr, 0};
  switch (link::DecodeFrame(frame_, n, scratch, &view)) {
    case link::kFrameOk:
      break;
    case link::kFrameBadCobs:
      Bump(&counters_.bad_cobs);
      return false;
    case link::kFrameTooShort:
      Bump(&counters_.too_short);
      return false;
    case link::kFrameBadCrc:
      Bump(&counters_.bad_crc);
      return false;
    case link::kFrameBadVersion:
      Bump(&counters_.bad_version);
      return false;
  }
  link::Reader r(view.body, view.body_size);
  bool ok = false;
  switch (view.type) {
    case link::kDriveCommand:
      ok = message_.drive.Decode(r);
      break;
    case link::kClearLatch:
      ok = message_.clear.Decode(r);
      break;
    case link::kSetCalibration:
      ok = message_.calibration.Decode(r);
      break;
    case link::kSetConfig:
      ok = message_.config.Decode(r);
      break;
    default:
      Bump(&counters_.unknown_type);
      return false;
  }
  if (!ok) {
    Bump(&counters_.bad_length);
    return false;
  }
  const bool silent = static_cast<uint32_t>(now_us - last_accept_us_) >= options_.resync_silence_us;
  const uint16_t ahead = static_cast<uint16_t>(view.seq - last_seq_);
  if (have_seq_ && !silent && (ahead == 0 || ahead >= 0x8000u)) {
    Bump(&counters_.stale_seq);
    return false;
  }
  have_seq_ = true;
  last_seq_ = view.seq;
  last_accept_us_ = now_us;
  message_.type = view.type;
  message_.seq = view.seq;
  Bump(&counters_.frames);
  return true;
}

}  // namespace firmware
}  // namespace autopilot
