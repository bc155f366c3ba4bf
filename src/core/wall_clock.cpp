#include "autopilot/core/wall_clock.hpp"

#include <chrono>

namespace autopilot::core {

TimeUs UnixNowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace autopilot::core
