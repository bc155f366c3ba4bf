#pragma once
// Encoding of in-process messages whose payload is an LCM type (lcm-gen, package autopilot)
// into the bytes that telemetry publishes and logs: the channel's header is written into the
// payload's `header` field, so the log carries sample time, publish time, sequence and valid.
// Thread-safety: the encoder is a pure function.

#include <cstdint>
#include <vector>

#include "autopilot/core/channel.hpp"
#include "autopilot/header_t.hpp"

namespace autopilot::telemetry {

template <class T>
concept LcmMessage = requires(T t, void* buf) {
  { t.header } -> std::convertible_to<autopilot::header_t>;
  { t.getEncodedSize() } -> std::convertible_to<int>;
  { t.encode(buf, 0, 0) } -> std::convertible_to<int>;
};

inline autopilot::header_t ToLcmHeader(const core::Header& h) {
  autopilot::header_t out{};
  out.sample_time_us = h.sample_time_us;
  out.publish_time_us = h.publish_time_us;
  out.seq = h.seq;
  out.valid = h.valid;
  return out;
}

template <LcmMessage T>
core::Encoder<T> LcmEncoder() {
  return [](const core::Message<T>& message, std::vector<std::uint8_t>* out) {
    T copy = message.payload;
    copy.header = ToLcmHeader(message.header);
    const int size = copy.getEncodedSize();
    out->resize(static_cast<std::size_t>(size));
    copy.encode(out->data(), 0, size);
  };
}

}  // namespace autopilot::telemetry
