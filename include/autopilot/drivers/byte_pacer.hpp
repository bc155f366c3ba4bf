#pragma once
// BytePacer: the timing of a UART line, so that a simulated device emits bytes no faster than the
// real one: at `baud` bits/s with `bits_per_byte` bits per byte (8N1 = start + 8 + stop = 10), a
// byte counts as sent when its last bit has left the line. Bytes queued while the line is busy
// follow back to back; a line that went idle starts again at the time of the next Enqueue.
// Units: times in us on the caller's clock; baud in bits/s.
// Thread-safety: none (a plain value); pure: time is an input.
// Edges: times are exact in integers (byte k of a burst is due at start + ceil(k*bits*1e6/baud));
// a `now_us` earlier than one seen before counts as the latest seen (time never moves back);
// MarkSent beyond the due count is clamped.

#include <cstddef>
#include <cstdint>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::drivers {

struct BytePacerOptions {
  int baud = 128000;       // line rate, bits/s, in [50, 12'000'000]
  int bits_per_byte = 10;  // start + data + parity + stop bits, in [7, 13] (8N1: 10)
  core::Status Validate() const;
};

class BytePacer {
 public:
  // `options` must be valid (Validate()); invalid ones abort.
  explicit BytePacer(const BytePacerOptions& options);

  // `n` more bytes are handed to the line at `now_us`.
  void Enqueue(std::size_t n, core::TimeUs now_us);
  // How many queued bytes have been fully sent by `now_us`.
  std::size_t Due(core::TimeUs now_us) const;
  // Removes `n` (at most Due(now)) bytes from the queue: they were written out.
  void MarkSent(std::size_t n, core::TimeUs now_us);
  // When the next queued byte is due; `now_us` itself when nothing is queued.
  core::TimeUs NextDueUs(core::TimeUs now_us) const;
  std::size_t queued() const { return queued_; }
  // The time for `n` bytes on this line, rounded up, us.
  core::DurationUs DurationForBytesUs(std::size_t n) const;

 private:
  core::TimeUs DueTimeUs(std::uint64_t k) const;  // end of byte k (1-based) since the epoch
  void Rebase();

  std::int64_t bit_us_num_;  // bits_per_byte * 1e6: a byte lasts bit_us_num_ / baud_ us
  std::int64_t baud_;
  std::uint64_t rebase_bytes_;  // a whole number of us passes every rebase_bytes_ bytes
  core::TimeUs epoch_us_ = 0;   // start of the current burst
  std::uint64_t sent_ = 0;      // bytes of this burst already sent
  std::size_t queued_ = 0;      // bytes of this burst still queued
  core::TimeUs last_now_us_ = 0;
};

}  // namespace autopilot::drivers
