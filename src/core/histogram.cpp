#include "autopilot/core/histogram.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace autopilot::core {
namespace {
constexpr std::int64_t kLinearLimit = std::int64_t{2} << DurationHistogram::kSubBucketBits;  // 64
}  // namespace

std::size_t DurationHistogram::BucketIndex(std::int64_t value_us) {
  if (value_us < kLinearLimit) return static_cast<std::size_t>(std::max<std::int64_t>(value_us, 0));
  const auto v = static_cast<std::uint64_t>(value_us);
  const int msb = 63 - std::countl_zero(v);  // >= kSubBucketBits + 1
  if (msb > kMaxExponent) return kNumBuckets - 1;
  const int shift = msb - kSubBucketBits;
  const auto sub = static_cast<std::size_t>((v >> shift) & ((1u << kSubBucketBits) - 1));
  return static_cast<std::size_t>(kLinearLimit) +
         static_cast<std::size_t>(msb - kSubBucketBits - 1) * (1u << kSubBucketBits) + sub;
}

std::int64_t DurationHistogram::BucketUpperEdge(std::size_t index) {
  if (index < static_cast<std::size_t>(kLinearLimit)) return static_cast<std::int64_t>(index);
  const std::size_t rel = index - static_cast<std::size_t>(kLinearLimit);
  const int msb = static_cast<int>(rel >> kSubBucketBits) + kSubBucketBits + 1;
  const std::int64_t sub = static_cast<std::int64_t>(rel & ((1u << kSubBucketBits) - 1));
  const int shift = msb - kSubBucketBits;
  const std::int64_t lower = ((std::int64_t{1} << kSubBucketBits) | sub) << shift;
  return lower + (std::int64_t{1} << shift) - 1;
}

void DurationHistogram::Record(std::int64_t value_us) {
  value_us = std::max<std::int64_t>(value_us, 0);
  counts_[BucketIndex(value_us)].fetch_add(1, std::memory_order_relaxed);
  count_.fetch_add(1, std::memory_order_relaxed);
  std::int64_t seen = max_.load(std::memory_order_relaxed);
  while (value_us > seen &&
         !max_.compare_exchange_weak(seen, value_us, std::memory_order_relaxed)) {
  }
}

std::int64_t DurationHistogram::Quantile(double q) const {
  std::int64_t total = 0;
  for (const auto& c : counts_) total += c.load(std::memory_order_relaxed);
  if (total == 0) return 0;
  // The smallest value v such that at least ceil(q * total) samples are <= v.
  const auto rank = std::max<std::int64_t>(
      1, static_cast<std::int64_t>(std::ceil(q * static_cast<double>(total))));
  std::int64_t seen = 0;
  for (std::size_t i = 0; i < kNumBuckets; ++i) {
    seen += counts_[i].load(std::memory_order_relaxed);
    if (seen >= rank) return std::min(BucketUpperEdge(i), max_.load(std::memory_order_relaxed));
  }
  return max_.load(std::memory_order_relaxed);
}

Percentiles DurationHistogram::Snapshot() const {
  Percentiles p;
  p.count = count_.load(std::memory_order_relaxed);
  p.p50 = Quantile(0.50);
  p.p99 = Quantile(0.99);
  p.max = max_.load(std::memory_order_relaxed);
  return p;
}

}  // namespace autopilot::core
