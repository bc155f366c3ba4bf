#pragma once
// A fixed-size log-linear histogram of non-negative durations (us) for p50/p99/max without
// allocation on the hot path. Buckets are exact below 64 us and about 3 % wide above (32 linear
// sub-buckets per power of two), up to ~2^40 us; larger values land in the last bucket.
// Thread-safety: Record() from one or many threads and Snapshot() from any thread concurrently
// (relaxed atomics: a snapshot taken during a Record may miss that one sample).

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace autopilot::core {

struct Percentiles {
  std::int64_t count = 0;
  std::int64_t p50 = 0;  // upper edge of the bucket holding the quantile; exact below 64
  std::int64_t p99 = 0;
  std::int64_t max = 0;  // exact
};

class DurationHistogram {
 public:
  static constexpr int kSubBucketBits = 5;
  static constexpr int kMaxExponent = 40;
  static constexpr std::size_t kNumBuckets =
      (2u << kSubBucketBits) +
      static_cast<std::size_t>(kMaxExponent - kSubBucketBits) * (1u << kSubBucketBits);

  // Negative values (a clock read out of order) are recorded as 0.
  void Record(std::int64_t value_us);
  Percentiles Snapshot() const;
  // Quantile q in [0, 1]; 0 when empty.
  std::int64_t Quantile(double q) const;

  static std::size_t BucketIndex(std::int64_t value_us);
  static std::int64_t BucketUpperEdge(std::size_t index);

 private:
  std::array<std::atomic<std::int64_t>, kNumBuckets> counts_{};
  std::atomic<std::int64_t> count_{0};
  std::atomic<std::int64_t> max_{0};
};

}  // namespace autopilot::core
