#include "autopilot/drivers/link.hpp"

namespace autopilot::drivers {

namespace {

template <class M>
bool DecodeBody(const link::FrameView& v, LinkPayload* payload) {
  M m{};
  link::Reader r(v.body, v.body_size);
  if (!m.Decode(r)) return false;
  *payload = m;
  return true;
}

}  // namespace

void LinkDecoder::Feed(std::span<const std::uint8_t> bytes, core::TimeUs receive_time_us,
                       std::vector<LinkMessage>* out) {
  counters_.bytes += static_cast<std::int64_t>(bytes.size());
  for (const std::uint8_t b : bytes) {
    if (b == 0) {
      EndOfFrame(receive_time_us, out);
      continue;
    }
    if (size_ >= sizeof(frame_)) {
      if (!overflow_) ++counters_.oversize;
      overflow_ = true;
      ++counters_.skipped_bytes;
      continue;
    }
    frame_[size_++] = b;
  }
}

void LinkDecoder::EndOfFrame(core::TimeUs receive_time_us, std::vector<LinkMessage>* out) {
  const std::size_t n = size_;
  const bool overflowed = overflow_;
  size_ = 0;
  overflow_ = false;
  if (overflowed) {
    counters_.skipped_bytes += static_cast<std::int64_t>(n);
    return;
  }
  if (n == 0) return;  // back-to-back delimiters: the sender's resync marker, not an error
  std::uint8_t scratch[link::kMaxPayload + link::kCrcSize];
  link::FrameView view{};
  const link::FrameError err = link::DecodeFrame(frame_, n, scratch, &view);
  if (err != link::kFrameOk) {
    switch (err) {
      case link::kFrameBadCobs:
        ++counters_.bad_cobs;
        break;
      case link::kFrameTooShort:
        ++counters_.bad_length;
        break;
      case link::kFrameBadCrc:
        ++counters_.bad_crc;
        break;
      case link::kFrameBadVersion:
        ++counters_.bad_version;
        break;
      case link::kFrameOk:
        break;
    }
    counters_.skipped_bytes += static_cast<std::int64_t>(n);
    return;
  }
  LinkMessage m;
  m.type = view.type;
  m.seq = view.seq;
  m.receive_time_us = receive_time_us;
  bool ok = false;
  switch (view.type) {
    case link::kHello:
      ok = DecodeBody<link::Hello>(view, &m.payload);
      break;
    case link::kTelemetry:
      ok = DecodeBody<link::Telemetry>(view, &m.payload);
      break;
    case link::kDriveCommand:
      ok = DecodeBody<link::DriveCommand>(view, &m.payload);
      break;
    case link::kClearLatch:
      ok = DecodeBody<link::ClearLatch>(view, &m.payload);
      break;
    case link::kSetCalibration:
      ok = DecodeBody<link::SetCalibration>(view, &m.payload);
      break;
    case link::kSetConfig:
      ok = DecodeBody<link::SetConfig>(view, &m.payload);
      break;
    default:
      ++counters_.unknown_type;
      counters_.skipped_bytes += static_cast<std::int64_t>(n);
      return;
  }
  if (!ok) {
    ++counters_.bad_length;
    counters_.skipped_bytes += static_cast<std::int64_t>(n);
    return;
  }
  if (have_seq_) {
    const auto gap = static_cast<std::uint16_t>(view.seq - last_seq_ - 1);
    // A gap larger than half the sequence space is a restart of the sender, not a loss.
    if (gap != 0 && gap < 0x8000) counters_.seq_gaps += gap;
  }
  have_seq_ = true;
  last_seq_ = view.seq;
  ++counters_.frames;
  out->push_back(std::move(m));
}

}  // namespace autopilot::drivers
