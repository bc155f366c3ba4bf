#include <gtest/gtest.h>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::core {
namespace {

TEST(ClockTest, VirtualClockMovesOnlyWhenAdvanced) {
  VirtualClock clock(100);
  EXPECT_TRUE(clock.IsVirtual());
  EXPECT_EQ(clock.NowUs(), 100);
  clock.AdvanceTo(100);
  clock.AdvanceTo(250);
  EXPECT_EQ(clock.NowUs(), 250);
  EXPECT_DEATH(clock.AdvanceTo(249), "behind now");
}

TEST(ClockTest, SteadyClockIsMonotonic) {
  SteadyClock clock;
  EXPECT_FALSE(clock.IsVirtual());
  TimeUs last = clock.NowUs();
  for (int i = 0; i < 1000; ++i) {
    const TimeUs now = clock.NowUs();
    EXPECT_GE(now, last);
    last = now;
  }
}

TEST(TimeTest, Conversions) {
  EXPECT_EQ(PeriodFromRateUs(100.0), 10'000);
  EXPECT_EQ(PeriodFromRateUs(7.0), 142'857);
  EXPECT_EQ(PeriodFromRateUs(0.0), 0);
  EXPECT_EQ(FromSeconds(1.5), 1'500'000);
  EXPECT_EQ(FromSeconds(-0.25), -250'000);
  EXPECT_DOUBLE_EQ(ToSeconds(2'500'000), 2.5);
}

StatusOr<int> Half(int v) {
  if (v % 2 != 0) return InvalidArgumentError("odd: " + std::to_string(v));
  return v / 2;
}

Status UseHalf(int v, int* out) {
  auto h = Half(v);
  AUTOPILOT_RETURN_IF_ERROR(h.status());
  *out = *h;
  return Status::Ok();
}

TEST(StatusTest, StatusOrCarriesValueOrReason) {
  int out = 0;
  EXPECT_TRUE(UseHalf(8, &out).ok());
  EXPECT_EQ(out, 4);
  const Status s = UseHalf(3, &out);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.ToString(), "INVALID_ARGUMENT: odd: 3");
  EXPECT_DEATH((void)Half(3).value(), "no value");
}

}  // namespace
}  // namespace autopilot::core
