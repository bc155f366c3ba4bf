#include "autopilot/core/time.hpp"

#include <cstdio>
#include <cstdlib>
#include <ctime>

namespace autopilot::core {

TimeUs SteadyClock::NowUs() const {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<TimeUs>(ts.tv_sec) * kUsPerSecond + ts.tv_nsec / 1000;
}

void VirtualClock::AdvanceTo(TimeUs t_us) {
  const TimeUs now = now_us_.load(std::memory_order_relaxed);
  if (t_us < now) {
    std::fprintf(stderr, "fatal: VirtualClock::AdvanceTo(%lld) behind now %lld\n",
                 static_cast<long long>(t_us), static_cast<long long>(now));
    std::abort();
  }
  now_us_.store(t_us, std::memory_order_release);
}

}  // namespace autopilot::core
