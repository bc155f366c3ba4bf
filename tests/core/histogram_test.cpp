#include "autopilot/core/histogram.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <thread>
#include <vector>

namespace autopilot::core {
namespace {

TEST(DurationHistogramTest, ExactBelowSixtyFour) {
  DurationHistogram h;
  for (int v = 0; v < 64; ++v) h.Record(v);
  EXPECT_EQ(h.Quantile(0.5), 31);
  EXPECT_EQ(h.Snapshot().max, 63);
  EXPECT_EQ(h.Snapshot().count, 64);
}

TEST(DurationHistogramTest, BucketsCoverEveryValueOnce) {
  for (std::int64_t v : {64LL, 65LL, 127LL, 128LL, 1000LL, 123456LL, 1LL << 39, (1LL << 41) - 1}) {
    const std::size_t i = DurationHistogram::BucketIndex(v);
    ASSERT_LT(i, DurationHistogram::kNumBuckets);
    EXPECT_GE(DurationHistogram::BucketUpperEdge(i), v);
    if (i > 0 && v < (1LL << 41) - 1) {
      EXPECT_LT(DurationHistogram::BucketUpperEdge(i - 1), v);
    }
  }
}

TEST(DurationHistogramTest, QuantilesMatchSortedSamplesWithinBucketWidth) {
  std::mt19937_64 rng(42);
  std::lognormal_distribution<double> dist(6.0, 1.0);  // ~400 us median, long tail
  DurationHistogram h;
  std::vector<std::int64_t> samples;
  for (int i = 0; i < 100'000; ++i) {
    const auto v = static_cast<std::int64_t>(dist(rng));
    samples.push_back(v);
    h.Record(v);
  }
  std::sort(samples.begin(), samples.end());
  for (double q : {0.5, 0.9, 0.99}) {
    const std::int64_t exact =
        samples[static_cast<std::size_t>(q * static_cast<double>(samples.size())) - 1];
    const std::int64_t est = h.Quantile(q);
    EXPECT_GE(est, exact) << "q=" << q;
    EXPECT_LE(static_cast<double>(est), static_cast<double>(exact) * 1.035 + 1) << "q=" << q;
  }
  EXPECT_EQ(h.Snapshot().max, samples.back());
  DurationHistogram empty;
  EXPECT_EQ(empty.Quantile(0.99), 0);
  h.Record(-5);  // a clock read out of order counts as 0
  EXPECT_EQ(h.Snapshot().count, 100'001);
}

TEST(DurationHistogramTest, ConcurrentRecordAndSnapshot) {
  DurationHistogram h;
  std::vector<std::thread> writers;
  for (int w = 0; w < 2; ++w) {
    writers.emplace_back([&h, w] {
      for (int i = 0; i < 50'000; ++i) h.Record(i % 1000 + w);
    });
  }
  std::int64_t last = 0;
  for (int i = 0; i < 200; ++i) {
    const Percentiles p = h.Snapshot();
    EXPECT_GE(p.count, last);
    last = p.count;
  }
  for (auto& t : writers) t.join();
  EXPECT_EQ(h.Snapshot().count, 100'000);
  EXPECT_EQ(h.Snapshot().max, 1000);
}

}  // namespace
}  // namespace autopilot::core
