// X4PacketParser: byte chunks -> scan packets and replies, with per-sample times.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <utility>

#include "autopilot/drivers/ydlidar_x4.hpp"

namespace autopilot::drivers {
namespace {

std::uint16_t Le16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }

}  // namespace

core::Status X4ParserOptions::Validate() const {
  if (!(baud_rate >= 1200 && baud_rate <= 4'000'000)) {
    return core::InvalidArgumentError("baud_rate must be in [1200, 4000000]");
  }
  if (!(bits_per_byte >= 8 && bits_per_byte <= 13)) {
    return core::InvalidArgumentError("bits_per_byte must be in [8, 13]");
  }
  if (!(sample_rate_hz > 0.0 && sample_rate_hz <= 100'000.0)) {
    return core::InvalidArgumentError("sample_rate_hz must be in (0, 100000]");
  }
  if (!(measurement_to_send_us >= 0 && measurement_to_send_us <= 100'000)) {
    return core::InvalidArgumentError("measurement_to_send_us must be in [0, 100000]");
  }
  if (!(max_samples_per_packet >= 1 && max_samples_per_packet <= 255)) {
    return core::InvalidArgumentError("max_samples_per_packet must be in [1, 255]");
  }
  return core::Status::Ok();
}

X4PacketParser::X4PacketParser(const X4ParserOptions& options) : options_(options) {
  const core::Status status = options_.Validate();
  if (!status.ok()) {
    std::fprintf(stderr, "fatal: X4PacketParser: %s\n", status.ToString().c_str());
    std::abort();
  }
  byte_time_us_ = static_cast<double>(options_.bits_per_byte) * 1e6 / options_.baud_rate;
  sample_period_us_ = 1e6 / options_.sample_rate_hz;
  buf_.reserve(kX4MaxPacketBytes + kX4MaxFeedSliceBytes);
}

void X4PacketParser::Reset() {
  buf_offset_ += buf_.size();
  buf_.clear();
  head_ = 0;
  segments_.clear();
  popped_end_offset_ = buf_offset_;
  stream_begin_offset_ = buf_offset_;
  in_sync_ = true;
  have_prev_packet_ = false;
  prev_upper_bound_ = false;
  held_.reset();
  have_sample_time_ = false;
}

void X4PacketParser::Flush(std::vector<X4Packet>* packets) {
  if (!held_) return;
  Held held = std::move(*held_);
  held_.reset();
  Release(std::move(held.packet), held.last_sample_us, true, packets);
}

void X4PacketParser::Feed(std::span<const std::uint8_t> bytes, core::TimeUs rx_time_us,
                          std::vector<X4Packet>* packets, std::vector<X4Reply>* replies) {
  const double rx_us = static_cast<double>(rx_time_us);
  std::size_t done = 0;
  // Slices bound the buffer whatever the chunk size.
  while (done < bytes.size()) {
    const std::size_t n = std::min(kX4MaxFeedSliceBytes, bytes.size() - done);
    const std::size_t after = bytes.size() - done - n;  // bytes of this chunk still to come
    buf_.insert(buf_.end(), bytes.begin() + static_cast<std::ptrdiff_t>(done),
                bytes.begin() + static_cast<std::ptrdiff_t>(done + n));
    segments_.push_back(
        {buf_offset_ + buf_.size(), rx_us - static_cast<double>(after) * byte_time_us_});
    counters_.bytes += n;
    done += n;
    Process(packets, replies);
    if (head_ > 0) {
      buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(head_));
      buf_offset_ += head_;
      head_ = 0;
    }
    while (!segments_.empty() && segments_.front().end_offset <= buf_offset_) {
      popped_end_offset_ = segments_.front().end_offset;
      popped_last_byte_time_us_ = segments_.front().last_byte_time_us;
      segments_.pop_front();
    }
  }
}

double X4PacketParser::ByteTimeUs(std::uint64_t offset) const {
  if (offset < popped_end_offset_) return popped_last_byte_time_us_;  // only ever the last one
  for (const Segment& s : segments_) {
    if (offset < s.end_offset) {
      return s.last_byte_time_us - static_cast<double>(s.end_offset - 1 - offset) * byte_time_us_;
    }
  }
  return segments_.empty() ? 0.0 : segments_.back().last_byte_time_us;
}

void X4PacketParser::Skip() {
  ++head_;
  ++counters_.skipped_bytes;
  if (in_sync_) {
    ++counters_.resyncs;
    in_sync_ = false;
  }
}

void X4PacketParser::Consume(std::size_t n) {
  head_ += n;
  in_sync_ = true;
}

void X4PacketParser::Process(std::vector<X4Packet>* packets, std::vector<X4Reply>* replies) {
  while (true) {
    const std::size_t avail = buf_.size() - head_;
    if (avail == 0) return;
    const std::uint8_t* p = buf_.data() + head_;
    if (p[0] != 0xAA && p[0] != 0xA5) {
      Skip();
      continue;
    }
    if (avail < 2) return;
    if (p[0] == 0xAA && p[1] == 0x55) {
      if (avail < kX4PacketHeaderBytes) return;
      const std::size_t lsn = p[3];
      const std::uint16_t fsa = Le16(p + 4);
      const std::uint16_t lsa = Le16(p + 6);
      if (lsn == 0 || lsn > static_cast<std::size_t>(options_.max_samples_per_packet) ||
          (fsa & 1u) == 0 || (lsa & 1u) == 0) {
        ++counters_.bad_packets;
        Skip();
        continue;
      }
      const std::size_t len = kX4PacketHeaderBytes + 2 * lsn;
      if (avail < len) return;
      if (X4CheckCode({p, len}) != Le16(p + 8)) {
        ++counters_.bad_checksum;
        Skip();  // rescan from the next byte: a good packet may start inside this one
        continue;
      }
      DecodePacket(lsn, packets);
      Consume(len);
      continue;
    }
    if (p[0] == 0xA5 && p[1] == 0x5A) {
      if (avail < kX4ReplyHeaderBytes) return;
      const std::optional<X4ReplyHeader> header = DecodeX4ReplyHeader({p, avail});
      const std::optional<std::size_t> payload =
          header ? X4KnownReplyPayloadBytes(*header) : std::nullopt;
      if (!payload) {
        Skip();
        continue;
      }
      const std::size_t len = kX4ReplyHeaderBytes + *payload;
      if (avail < len) return;
      ++counters_.replies;
      if (replies != nullptr) {
        X4Reply reply;
        reply.header = *header;
        reply.payload.assign(p + kX4ReplyHeaderBytes, p + len);
        reply.time_us = std::llround(ByteTimeUs(buf_offset_ + head_ + len - 1));
        replies->push_back(std::move(reply));
      }
      // The samples after a scan reply do not continue anything before it.
      have_prev_packet_ = false;
      Consume(len);
      continue;
    }
    Skip();
  }
}

void X4PacketParser::DecodePacket(std::size_t n_samples, std::vector<X4Packet>* packets) {
  const std::uint8_t* p = buf_.data() + head_;
  const std::size_t len = kX4PacketHeaderBytes + 2 * n_samples;
  const std::uint64_t start_offset = buf_offset_ + head_;
  const double first_byte_us = ByteTimeUs(start_offset);
  const double send_start_us = first_byte_us - byte_time_us_;
  const double n = static_cast<double>(n_samples);

  // Timing model in the header: the line gives an upper bound, exact unless the packet waited.
  double last_us = send_start_us - static_cast<double>(options_.measurement_to_send_us);
  const bool line_busy =
      start_offset > stream_begin_offset_ &&
      std::abs(send_start_us - ByteTimeUs(start_offset - 1)) < 0.5 * byte_time_us_;
  const bool contiguous = have_prev_packet_ && prev_packet_end_offset_ == start_offset;
  bool upper_bound = false;
  if (line_busy) {
    if (contiguous) {
      last_us = std::min(last_us, prev_last_sample_us_ + n * sample_period_us_);
      upper_bound = prev_upper_bound_;
    } else {
      upper_bound = true;
    }
  }
  if (held_) {
    Held held = std::move(*held_);
    held_.reset();
    bool anchored = false;
    if (contiguous && !upper_bound) {
      held.last_sample_us = std::min(held.last_sample_us, last_us - n * sample_period_us_);
      anchored = true;
    }
    Release(std::move(held.packet), held.last_sample_us, !anchored, packets);
  }
  have_prev_packet_ = true;
  prev_packet_end_offset_ = start_offset + len;
  prev_last_sample_us_ = last_us;
  prev_upper_bound_ = upper_bound;

  const std::uint8_t ct = p[2];
  X4Packet packet;
  packet.start_of_revolution = (ct & 1u) != 0;
  packet.ct = ct;
  packet.device_frequency_hz = packet.start_of_revolution ? (ct >> 1) / 10.0 : 0.0;
  packet.first_byte_time_us = std::llround(first_byte_us);
  packet.samples.resize(n_samples);
  const double fsa_deg = X4DecodeAngleDeg(Le16(p + 4));
  const double lsa_deg = X4DecodeAngleDeg(Le16(p + 6));
  double diff_deg = lsa_deg - fsa_deg;
  if (diff_deg < 0.0) diff_deg += 360.0;
  const double step_deg = n_samples > 1 ? diff_deg / (n - 1.0) : 0.0;
  for (std::size_t i = 0; i < n_samples; ++i) {
    X4Sample& s = packet.samples[i];
    const double distance_mm = X4DistanceMm(Le16(p + kX4PacketHeaderBytes + 2 * i));
    s.raw_angle_deg = WrapX4Degrees(fsa_deg + static_cast<double>(i) * step_deg);
    s.device_angle_deg = WrapX4Degrees(s.raw_angle_deg + X4AngleCorrectionDeg(distance_mm));
    s.range_m = distance_mm * 1e-3;
  }
  if (upper_bound) {
    held_ = Held{std::move(packet), last_us};
  } else {
    Release(std::move(packet), last_us, false, packets);
  }
}

void X4PacketParser::Release(X4Packet packet, double last_sample_us, bool upper_bound,
                             std::vector<X4Packet>* packets) {
  ++counters_.packets;
  counters_.samples += packet.samples.size();
  if (packet.start_of_revolution) ++counters_.zero_packets;
  packet.time_is_upper_bound = upper_bound;
  const double last_index = static_cast<double>(packet.samples.size()) - 1.0;
  for (std::size_t i = 0; i < packet.samples.size(); ++i) {
    core::TimeUs t =
        std::llround(last_sample_us - (last_index - static_cast<double>(i)) * sample_period_us_);
    if (have_sample_time_ && t <= last_sample_time_us_) {
      t = last_sample_time_us_ < INT64_MAX ? last_sample_time_us_ + 1 : last_sample_time_us_;
    }
    packet.samples[i].time_us = t;
    last_sample_time_us_ = t;
    have_sample_time_ = true;
  }
  if (packets != nullptr) packets->push_back(std::move(packet));
}

}  // namespace autopilot::drivers
