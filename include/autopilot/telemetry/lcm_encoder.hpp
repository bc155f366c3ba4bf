#pragma once
// Encoding of in-process messages whose payload is an LCM type (lcm-gen, package autopilot)
// into the bytes that telemetry publishes and logs. The channel has already copied its header
// into the payload's `header` field at publish, so the log carries sample time, publish time,
// sequence and valid.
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

template <LcmMessage T>
core::Encoder<T> LcmEncoder() {
  return [](const core::Message<T>& message, std::vector<std::uint8_t>* out) {
    const int size = message.payload.getEncodedSize();
    out->resize(static_cast<std::size_t>(size));
    message.payload.encode(out->data(), 0, size);
  };
}

}  // namespace autopilot::telemetry
