#include "autopilot/drivers/byte_pacer.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <string>

namespace autopilot::drivers {

core::Status BytePacerOptions::Validate() const {
  if (baud < 50 || baud > 12'000'000) {
    return core::InvalidArgumentError("pacer: baud " + std::to_string(baud) +
                                      " outside [50, 12000000]");
  }
  if (bits_per_byte < 7 || bits_per_byte > 13) {
    return core::InvalidArgumentError("pacer: bits_per_byte " + std::to_string(bits_per_byte) +
                                      " outside [7, 13]");
  }
  return core::Status::Ok();
}

namespace {
// ceil(k * num / den) and floor(k * num / den) without overflow for the ranges used here:
// splitting k = q * den + r keeps every product below ~2e14.
std::uint64_t MulDivCeil(std::uint64_t k, std::uint64_t num, std::uint64_t den) {
  return (k / den) * num + ((k % den) * num + den - 1) / den;
}
std::uint64_t MulDivFloor(std::uint64_t k, std::uint64_t num, std::uint64_t den) {
  return (k / den) * num + ((k % den) * num) / den;
}
}  // namespace

BytePacer::BytePacer(const BytePacerOptions& options) {
  if (core::Status valid = options.Validate(); !valid.ok()) {
    std::fprintf(stderr, "fatal: BytePacer: %s\n", valid.message().c_str());
    std::abort();
  }
  bit_us_num_ = static_cast<std::int64_t>(options.bits_per_byte) * core::kUsPerSecond;
  baud_ = options.baud;
  rebase_bytes_ = static_cast<std::uint64_t>(baud_ / std::gcd(baud_, bit_us_num_));
}

core::TimeUs BytePacer::DueTimeUs(std::uint64_t k) const {
  return epoch_us_ +
         static_cast<core::DurationUs>(MulDivCeil(k, static_cast<std::uint64_t>(bit_us_num_),
                                                  static_cast<std::uint64_t>(baud_)));
}

core::DurationUs BytePacer::DurationForBytesUs(std::size_t n) const {
  return static_cast<core::DurationUs>(
      MulDivCeil(n, static_cast<std::uint64_t>(bit_us_num_), static_cast<std::uint64_t>(baud_)));
}

void BytePacer::Enqueue(std::size_t n, core::TimeUs now_us) {
  if (n == 0) return;
  last_now_us_ = std::max(last_now_us_, now_us);
  // An empty queue means the line finished its last byte: the new burst starts now.
  if (queued_ == 0) {
    epoch_us_ = last_now_us_;
    sent_ = 0;
  }
  queued_ += n;
}

std::size_t BytePacer::Due(core::TimeUs now_us) const {
  if (queued_ == 0) return 0;
  const core::TimeUs now = std::max(last_now_us_, now_us);
  const std::uint64_t done =
      MulDivFloor(static_cast<std::uint64_t>(now - epoch_us_), static_cast<std::uint64_t>(baud_),
                  static_cast<std::uint64_t>(bit_us_num_));
  if (done <= sent_) return 0;
  return static_cast<std::size_t>(std::min<std::uint64_t>(done - sent_, queued_));
}

void BytePacer::MarkSent(std::size_t n, core::TimeUs now_us) {
  n = std::min(n, Due(now_us));
  last_now_us_ = std::max(last_now_us_, now_us);
  queued_ -= n;
  sent_ += n;
  Rebase();
}

core::TimeUs BytePacer::NextDueUs(core::TimeUs now_us) const {
  if (queued_ == 0) return std::max(last_now_us_, now_us);
  return DueTimeUs(sent_ + 1);
}

void BytePacer::Rebase() {
  // Every rebase_bytes_ bytes the line has used a whole number of microseconds: moving the
  // epoch by that keeps the schedule exact and the products small on endless streams.
  if (sent_ < rebase_bytes_) return;
  const std::uint64_t blocks = sent_ / rebase_bytes_;
  epoch_us_ += static_cast<core::DurationUs>(
      blocks * MulDivCeil(rebase_bytes_, static_cast<std::uint64_t>(bit_us_num_),
                          static_cast<std::uint64_t>(baud_)));
  sent_ -= blocks * rebase_bytes_;
}

}  // namespace autopilot::drivers
